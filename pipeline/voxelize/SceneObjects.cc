#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/voxelize/SceneObjects.h>

#include <glm/common.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <map>
#include <utility>

namespace metamer {

namespace fs = std::filesystem;

namespace {
/// glTF and VRML97 coordinates are metres (3MF readers convert the file's unit to mm).
bool inMetres(const std::string& path) {
    std::string name = fs::path(path).filename().string();
    std::transform(name.begin(), name.end(), name.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    const std::string ext = fs::path(name).extension().string();
    return ext == ".gltf" || ext == ".glb" || ext == ".wrl" || ext == ".wrz" ||
           (ext == ".gz" && fs::path(name).stem().extension() == ".wrl");
}
/// A shader whose normalised print coordinates run over a box of its own (the scene key
/// "shader_box") rather than the whole print's: it rewrites them from the voxel's position.
class BoxedShader final : public SurfaceShader {
public:
    BoxedShader(std::shared_ptr<const SurfaceShader> inner, const glm::dvec3& lo,
                const glm::dvec3& hi)
        : mInner(std::move(inner)), mLo(lo), mSize(hi - lo) {}

    void shade(ShadeSample* samples, size_t n) const override {
        for (size_t i = 0; i < n; ++i)
            samples[i].printCoord = (samples[i].positionMm - mLo) / mSize;
        mInner->shade(samples, n);
    }

private:
    std::shared_ptr<const SurfaceShader> mInner;
    glm::dvec3 mLo, mSize;
};

/// The key under which a mesh file is read once: its canonical path where it exists.
std::string meshKey(const std::string& path) {
    std::error_code ec;
    const fs::path canonical = fs::weakly_canonical(path, ec);
    return ec ? fs::absolute(path).lexically_normal().string() : canonical.string();
}
} // namespace

void transformMesh(MeshPart& part, const glm::dmat4& m) {
    for (auto& v : part.positions) {
        const glm::dvec3 p = v;
        v = glm::dvec3(m[0][0] * p.x + m[1][0] * p.y + m[2][0] * p.z + m[3][0],
                       m[0][1] * p.x + m[1][1] * p.y + m[2][1] * p.z + m[3][1],
                       m[0][2] * p.x + m[1][2] * p.y + m[2][2] * p.z + m[3][2]);
    }
    if (glm::determinant(glm::dmat3(m)) < 0.0) {
        for (auto& t : part.triangles)
            std::swap(t[1], t[2]);
        for (size_t k = 0; k + 2 < part.cornerTexcoords.size(); k += 3)
            std::swap(part.cornerTexcoords[k + 1], part.cornerTexcoords[k + 2]);
    }
}

LoadedScene loadScene(const Scene& scene, const SceneOverrides& overrides) {
    LoadedScene out;
    if (overrides.voxel)
        out.voxel = *overrides.voxel;
    else if (scene.voxel)
        out.voxel = *scene.voxel;
    const std::optional<double> scale = overrides.scale ? overrides.scale : scene.scale;
    const std::optional<double> size =
        overrides.size ? overrides.size : (overrides.scale ? std::nullopt : scene.size);
    if (scale && size) throw UsageError("give either a scale or a size, not both");
    if (scale && !(*scale > 0 && std::isfinite(*scale)))
        throw UsageError("the scale must be a positive number");
    if (size && !(*size > 0 && std::isfinite(*size)))
        throw UsageError("the size must be a positive number of mm");
    out.scale = scale.value_or(1.0);
    // A plain value for later (GCC 12 takes *size below for a maybe-uninitialised read).
    const double sizeMm = size.value_or(0.0);

    // One read per distinct file: how many objects use each, so the last one takes the parts
    // instead of a copy (a file used once is never copied).
    std::map<std::string, size_t> uses;
    for (const auto& so : scene.objects)
        ++uses[meshKey(so.mesh)];
    std::map<std::string, std::vector<MeshPart>> cache;
    // Per scene object with a shader box: its first object, how many, the box in mm (before size).
    struct Boxed {
        size_t first, count;
        glm::dvec3 lo, hi;
    };
    std::vector<Boxed> boxed;

    for (size_t k = 0; k < scene.objects.size(); ++k) {
        const SceneObject& so = scene.objects[k];
        const std::string key = meshKey(so.mesh);
        auto cached = cache.find(key);
        if (cached == cache.end()) {
            cached = cache.emplace(key, readMesh(so.mesh, overrides.read)).first;
            ++out.meshReads;
            out.inputs.push_back(so.mesh);
        }
        std::vector<MeshPart> parts;
        if (--uses[key] == 0) {
            parts = std::move(cached->second);
            cache.erase(cached);
        } else {
            parts = cached->second;
        }
        const double fileUnit = inMetres(so.mesh) ? 1000.0 : 1.0;
        const double unit = fileUnit * out.scale;
        std::shared_ptr<const SurfaceShader> shader;
        if (so.shader)
            shader = SurfaceShaderRegistry::instance().create("shader", so.shader->type,
                                                              so.shader->params, so.shader->where);
        if (shader && so.shaderBox)
            boxed.push_back({out.objects.size(), parts.size(), (*so.shaderBox)[0] * out.scale,
                             (*so.shaderBox)[1] * out.scale});
        const std::string baseName = so.name.empty() ? fs::path(so.mesh).stem().string() : so.name;
        for (size_t p = 0; p < parts.size(); ++p) {
            VoxelizeObject obj;
            obj.name =
                parts.size() == 1
                    ? baseName
                    : baseName + "/" + (parts[p].name.empty() ? std::to_string(p) : parts[p].name);
            obj.source = so.mesh + (parts.size() == 1 ? "" : " (" + obj.name + ")");
            obj.priority = so.priority.value_or(0);
            obj.rgba = so.rgba;
            obj.alpha = so.alpha;
            obj.cmykg = so.cmykg;
            obj.shader = shader;
            obj.mesh = std::move(parts[p]);
            if (so.transform) {
                // Placed in scene units, then scaled to mm.
                for (auto& v : obj.mesh.positions)
                    v *= fileUnit;
                transformMesh(obj.mesh, transformMatrix(*so.transform));
                for (auto& v : obj.mesh.positions)
                    v *= out.scale;
            } else {
                for (auto& v : obj.mesh.positions)
                    v *= unit; // as before transforms existed
            }
            out.objects.push_back(std::move(obj));
        }
    }
    if (size) {
        glm::dvec3 lo(1e300), hi(-1e300);
        for (const auto& o : out.objects)
            for (const auto& v : o.mesh.positions) {
                lo = glm::min(lo, v);
                hi = glm::max(hi, v);
            }
        const glm::dvec3 e = hi - lo;
        const double longest = std::max({e.x, e.y, e.z});
        if (!(longest > 0)) throw InputError("the scene has no extent to scale to a size");
        const double f = sizeMm / longest;
        for (auto& o : out.objects)
            for (auto& v : o.mesh.positions)
                v = lo + (v - lo) * f;
        out.scale *= f;
        out.offset = lo * (1.0 - f);
        for (auto& b : boxed) {
            b.lo = lo + (b.lo - lo) * f;
            b.hi = lo + (b.hi - lo) * f;
        }
    }
    for (const auto& b : boxed) {
        const auto framed =
            std::make_shared<const BoxedShader>(out.objects[b.first].shader, b.lo, b.hi);
        for (size_t o = b.first; o < b.first + b.count; ++o)
            out.objects[o].shader = framed;
    }
    return out;
}

} // namespace metamer
