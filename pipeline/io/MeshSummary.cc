#include <metamer/io/MeshSummary.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstring>
#include <fmt/format.h>
#include <set>

namespace metamer {

namespace {
std::array<uint32_t, 4> key(const glm::vec4& c) {
    std::array<uint32_t, 4> k;
    std::memcpy(k.data(), &c[0], sizeof(k));
    return k;
}
} // namespace

std::vector<MeshBodySummary> summarizeMesh(const std::vector<MeshPart>& parts) {
    std::vector<MeshBodySummary> out;
    for (const MeshPart& p : parts) {
        MeshBodySummary b;
        b.name = p.name;
        b.vertices = p.positions.size();
        b.triangles = p.triangles.size();
        std::set<std::array<uint32_t, 4>> colors;
        std::set<int> usedMaterials;
        for (size_t f = 0; f < p.triangles.size(); ++f) {
            const int m = p.faceMaterial.empty() ? -1 : p.faceMaterial[f];
            if (m >= 0) usedMaterials.insert(m);
            if (m >= 0 && p.materials[size_t(m)].texture >= 0 && !p.cornerTexcoords.empty())
                ++b.texturedTriangles;
        }
        std::set<int> usedTextures;
        for (const int m : usedMaterials) {
            const Material& mat = p.materials[size_t(m)];
            colors.insert(key(mat.baseColor));
            b.translucent |= mat.baseColor.a < 1.0f;
            if (mat.texture >= 0 && usedTextures.insert(mat.texture).second)
                b.textures.push_back((mat.name.empty() ? "" : mat.name + ": ") +
                                     p.textures[size_t(mat.texture)].path);
        }
        for (const auto& c : p.vertexColors) {
            colors.insert(key(c));
            b.translucent |= c.a < 1.0f;
        }
        for (const auto& c : p.faceColors) {
            colors.insert(key(c));
            b.translucent |= c.a < 1.0f;
        }
        b.distinctColors = colors.size();
        if (!p.positions.empty()) {
            for (int k = 0; k < 3; ++k)
                b.bboxMin[k] = b.bboxMax[k] = p.positions[0][k];
            for (const auto& v : p.positions)
                for (int k = 0; k < 3; ++k) {
                    b.bboxMin[k] = std::min(b.bboxMin[k], v[k]);
                    b.bboxMax[k] = std::max(b.bboxMax[k], v[k]);
                }
        }
        out.push_back(std::move(b));
    }
    return out;
}

std::string formatMeshSummary(const std::string& path, const std::vector<MeshBodySummary>& bodies) {
    std::string out = path + "\n";
    size_t triangles = 0, textured = 0;
    std::set<std::string> textures;
    for (size_t i = 0; i < bodies.size(); ++i) {
        const MeshBodySummary& b = bodies[i];
        triangles += b.triangles;
        textured += b.texturedTriangles;
        textures.insert(b.textures.begin(), b.textures.end());
        out += fmt::format("  body {} '{}': {} triangles, {} vertices, {} textures ({} textured "
                           "triangles), {} colours{}, box ({:.4g}, {:.4g}, {:.4g})..({:.4g}, "
                           "{:.4g}, {:.4g})\n",
                           i + 1, b.name, b.triangles, b.vertices, b.textures.size(),
                           b.texturedTriangles, b.distinctColors,
                           b.translucent ? ", translucent" : "", b.bboxMin[0], b.bboxMin[1],
                           b.bboxMin[2], b.bboxMax[0], b.bboxMax[1], b.bboxMax[2]);
        for (const auto& t : b.textures)
            out += "    texture " + t + "\n";
    }
    out += fmt::format("bodies: {}\ntriangles: {} ({} textured)\ntextures: {}\n", bodies.size(),
                       triangles, textured, textures.size());
    return out;
}

} // namespace metamer
