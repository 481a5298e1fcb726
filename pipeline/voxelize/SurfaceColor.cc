#include "SurfaceColor.h"

#include <glm/common.hpp>

namespace metamer {
namespace detail {

SurfaceColor::SurfaceColor(const MeshPart& mesh, TextureSampler& sampler)
    : mMesh(mesh), mSampler(sampler) {
    const std::string context = mesh.sourceFile + (mesh.name.empty() ? "" : " (" + mesh.name + ")");
    for (const auto& t : mesh.textures)
        mHandles.push_back(sampler.open(t, context));
}

glm::vec4 SurfaceColor::at(uint32_t f, const glm::dvec3& w) const {
    glm::vec4 rgba(1.0f);
    const int material = mMesh.faceMaterial.empty() ? -1 : mMesh.faceMaterial[f];
    const Material* m = material >= 0 ? &mMesh.materials[size_t(material)] : nullptr;
    if (m) {
        rgba *= m->baseColor;
        if (m->texture >= 0 && !mMesh.cornerTexcoords.empty()) {
            const glm::vec2* uv = &mMesh.cornerTexcoords[3 * size_t(f)];
            const glm::vec2 st = float(w.x) * uv[0] + float(w.y) * uv[1] + float(w.z) * uv[2];
            rgba *= mSampler.sample(mHandles[size_t(m->texture)], st);
        }
    }
    if (!mMesh.vertexColors.empty()) {
        const glm::uvec3 t = mMesh.triangles[f];
        rgba *= float(w.x) * mMesh.vertexColors[t[0]] + float(w.y) * mMesh.vertexColors[t[1]] +
                float(w.z) * mMesh.vertexColors[t[2]];
    }
    if (!mMesh.faceColors.empty()) rgba *= mMesh.faceColors[f];
    rgba = glm::clamp(rgba, glm::vec4(0.0f), glm::vec4(1.0f));
    // The alpha mode acts on the whole product at this point (so per texel): glTF's MASK
    // compares factor × texture × COLOR_0, and OPAQUE ignores the texture's alpha as well.
    if (m) {
        switch (m->alphaMode) {
        case Material::AlphaMode::Keep:
            break;
        case Material::AlphaMode::Opaque:
            rgba.a = 1.0f;
            break;
        case Material::AlphaMode::Mask:
            if (rgba.a >= m->alphaCutoff) rgba.a = 1.0f;
            break;
        }
    }
    return rgba;
}

} // namespace detail
} // namespace metamer
