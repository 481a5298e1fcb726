#include "Tools.h"

#include <metamer/voxelize/Voxelize.h>

#include <metamer/core/Error.h>
#include <metamer/core/RunReport.h>

#include <cstdio>
#include <filesystem>
#include <fmt/format.h>

namespace metamer {
namespace cli {

std::vector<OptionSpec> sceneOptions() {
    return {
        {"voxel", 0, "X,Y,Z",
         "Voxel size in mm (default 0.0423,0.0847,0.027: the J750's 600 × "
         "300 dpi and 27 µm layers). Overrides the scene file's."},
        {"scale", 0, "S",
         "Mesh units → mm (default 1; glTF and VRML files are in metres, so "
         "they get 1000 × S; 3MF files give their unit)."},
        {"size", 0, "MM", "Scale the whole print so its longest side is MM millimetres."},
        {"merge-parts", 0, "",
         "Make each glTF, 3MF or VRML file one object instead of one "
         "object per mesh instance, build item or top-level shape."},
        {"missing-texture", 0, "R,G,B,A",
         "Use this RGBA (0..1) where a texture is missing or "
         "unreadable, instead of failing."},
    };
}

SceneOverrides sceneOverrides(const Args& args) {
    SceneOverrides o;
    if (args.has("voxel")) {
        const auto v = args.numbers("voxel", 3);
        for (double x : v)
            if (!(x > 0)) throw UsageError("--voxel: sizes must be positive mm");
        o.voxel = glm::dvec3(v[0], v[1], v[2]);
    }
    if (args.has("scale")) {
        o.scale = args.number("scale");
        if (!(*o.scale > 0)) throw UsageError("--scale must be positive");
    }
    if (args.has("size")) {
        o.size = args.number("size");
        if (!(*o.size > 0)) throw UsageError("--size must be a positive number of mm");
    }
    if (o.scale && o.size) throw UsageError("give --scale or --size, not both");
    o.read.splitParts = !args.has("merge-parts");
    if (args.has("missing-texture")) {
        const auto c = args.numbers("missing-texture", 4);
        for (double x : c)
            if (x < 0 || x > 1) throw UsageError("--missing-texture: values must be in 0..1");
        o.read.missingTextureColor = glm::vec4(c[0], c[1], c[2], c[3]);
    }
    return o;
}

Scene sceneFromInputs(const std::vector<std::string>& inputs) {
    bool anyScene = false;
    for (const auto& in : inputs)
        anyScene = anyScene || isSceneFile(in);
    if (anyScene) {
        if (inputs.size() != 1) throw UsageError("give one scene file, or mesh files, not both");
        RunReport::current().addInput(inputs[0]);
        return readScene(inputs[0]);
    }
    return sceneFromMeshFiles(inputs);
}

void checkOutputPath(const std::string& output, const std::vector<std::string>& inputs,
                     const std::string& option, bool standardOutput) {
    namespace fs = std::filesystem;
    if (output == "-") {
        if (standardOutput) return;
        throw UsageError(option + " -: this output cannot go to standard output; name a file");
    }
    fs::path p(output);
    if (!p.has_filename()) p = p.parent_path(); // "DIR/"
    const fs::path parent = p.has_parent_path() ? p.parent_path() : fs::path(".");
    std::error_code ec;
    if (!fs::is_directory(parent, ec))
        throw InputError(option + " " + output + ": folder " + parent.string() + " does not exist");
    for (const auto& in : inputs)
        if (fs::exists(in, ec) && fs::exists(p, ec) && fs::equivalent(in, p, ec))
            throw UsageError(option + " " + output + ": is an input; refusing to overwrite it");
}

void checkDistinctOutputs(const std::vector<std::pair<std::string, std::string>>& outputs) {
    namespace fs = std::filesystem;
    const auto normal = [](const std::string& path) {
        fs::path p = fs::absolute(path).lexically_normal();
        if (!p.has_filename()) p = p.parent_path(); // "DIR/"
        return p;
    };
    std::error_code ec;
    for (size_t i = 0; i < outputs.size(); ++i)
        for (size_t j = i + 1; j < outputs.size(); ++j) {
            const fs::path a = normal(outputs[i].second), b = normal(outputs[j].second);
            if (a == b || (fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec)))
                throw UsageError(outputs[j].first + " " + outputs[j].second + ": is also the " +
                                 outputs[i].first + " output; give each output its own path");
        }
}

std::string planSummary(const VoxelizePlan& plan, const glm::dvec3& voxel) {
    return fmt::format("plan: {} x {} x {} voxels of {:.4g} x {:.4g} x {:.4g} mm ({:.3g} in the "
                       "bounding box), about {:.3g} surface voxels, about {:.0f} MB",
                       plan.dims.x, plan.dims.y, plan.dims.z, voxel.x, voxel.y, voxel.z,
                       plan.boundingBoxVoxels, plan.estimatedSurfaceVoxels,
                       plan.estimatedBytes / 1e6);
}

std::string volumeSummary(const SurfaceVolume& v) {
    std::string s;
    const glm::dvec3 size = glm::dvec3(v.dims) * v.voxelSize;
    s += fmt::format("print: {:.2f} x {:.2f} x {:.2f} mm from ({:.3f}, {:.3f}, {:.3f}) mm\n"
                     "grid:  {} x {} x {} voxels of {:.4g} x {:.4g} x {:.4g} mm ({:.4g} in the "
                     "bounding box)\n",
                     size.x, size.y, size.z, v.originMm.x, v.originMm.y, v.originMm.z, v.dims.x,
                     v.dims.y, v.dims.z, v.voxelSize.x, v.voxelSize.y, v.voxelSize.z,
                     double(v.dims.x) * v.dims.y * v.dims.z);
    uint64_t owned = 0, surface = 0;
    s += "objects:\n";
    for (const auto& o : v.objects) {
        s += fmt::format("  {:3}  {:<32} priority {:3}  {:12} voxels  {:10} surface{}\n", o.id,
                         o.name, o.priority, o.ownedVoxels, o.surfaceVoxels,
                         o.hasSolidGrid ? "  (solid grid)" : "");
        owned += o.ownedVoxels;
        surface += o.surfaceVoxels;
    }
    s += fmt::format("total: {} owned voxels, {} surface voxels\n", owned, surface);
    return s;
}

void reportVolumeCounts(const SurfaceVolume& v) {
    uint64_t owned = 0, surface = 0;
    for (const auto& o : v.objects) {
        owned += o.ownedVoxels;
        surface += o.surfaceVoxels;
    }
    auto& r = RunReport::current();
    r.setCount("objects", v.objects.size());
    r.setCount("owned_voxels", owned);
    r.setCount("surface_voxels", surface);
    r.setCount("bounding_box_voxels", uint64_t(v.dims.x) * uint64_t(v.dims.y) * uint64_t(v.dims.z));
    r.setCount("dims_x", uint64_t(v.dims.x));
    r.setCount("dims_y", uint64_t(v.dims.y));
    r.setCount("dims_z", uint64_t(v.dims.z));
}

int withMemoryRemedy(const std::function<int()>& work) {
    try {
        return work();
    } catch (const MemoryLimitError& e) {
        if (!(e.voxel.x > 0)) throw;
        throw MemoryLimitError(fmt::format("{}; use --voxel {:.4g},{:.4g},{:.4g} or a smaller "
                                           "--size",
                                           e.what(), e.voxel.x, e.voxel.y, e.voxel.z),
                               e.voxel);
    }
}

} // namespace cli
} // namespace metamer
