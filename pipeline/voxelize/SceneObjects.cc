#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/voxelize/SceneObjects.h>

#include <glm/common.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>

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
} // namespace

LoadedScene loadScene(const Scene& scene, const SceneOverrides& overrides) {
    LoadedScene out;
    if (overrides.voxel) out.voxel = *overrides.voxel;
    else if (scene.voxel) out.voxel = *scene.voxel;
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

    for (size_t k = 0; k < scene.objects.size(); ++k) {
        const SceneObject& so = scene.objects[k];
        std::vector<MeshPart> parts = readMesh(so.mesh, overrides.read);
        out.inputs.push_back(so.mesh);
        const double unit = (inMetres(so.mesh) ? 1000.0 : 1.0) * out.scale;
        std::shared_ptr<const SurfaceShader> shader;
        if (so.shader)
            shader = SurfaceShaderRegistry::instance().create("shader", so.shader->type,
                                                              so.shader->params, so.shader->where);
        const std::string baseName =
            so.name.empty() ? fs::path(so.mesh).stem().string() : so.name;
        for (size_t p = 0; p < parts.size(); ++p) {
            VoxelizeObject obj;
            obj.name = parts.size() == 1
                           ? baseName
                           : baseName + "/" +
                                 (parts[p].name.empty() ? std::to_string(p) : parts[p].name);
            obj.source = so.mesh + (parts.size() == 1 ? "" : " (" + obj.name + ")");
            obj.priority = so.priority.value_or(0);
            obj.rgba = so.rgba;
            obj.alpha = so.alpha;
            obj.cmykg = so.cmykg;
            obj.shader = shader;
            obj.mesh = std::move(parts[p]);
            for (auto& v : obj.mesh.positions) v *= unit;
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
        if (!(longest > 0)) throw InputError("the scene has no extent to scale to --size");
        const double f = sizeMm / longest;
        for (auto& o : out.objects)
            for (auto& v : o.mesh.positions) v = lo + (v - lo) * f;
        out.scale *= f;
    }
    return out;
}

} // namespace metamer
