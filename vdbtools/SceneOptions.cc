#include "Tools.h"

#include <metamer/core/Error.h>
#include <metamer/core/RunReport.h>

#include <cstdio>
#include <filesystem>

namespace metamer {
namespace cli {

std::vector<OptionSpec> sceneOptions() {
    return {
        {"voxel", 0, "X,Y,Z", "Voxel size in mm (default 0.0423,0.0847,0.027: the J750's 600 × "
                              "300 dpi and 27 µm layers). Overrides the scene file's."},
        {"scale", 0, "S", "Mesh units → mm (default 1; glTF and VRML files are in metres, so "
                          "they get 1000 × S; 3MF files give their unit)."},
        {"size", 0, "MM", "Scale the whole print so its longest side is MM millimetres."},
        {"merge-parts", 0, "", "Make each glTF, 3MF or VRML file one object instead of one "
                               "object per mesh instance, build item or top-level shape."},
        {"missing-texture", 0, "R,G,B,A", "Use this RGBA (0..1) where a texture is missing or "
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
    for (const auto& in : inputs) anyScene = anyScene || isSceneFile(in);
    if (anyScene) {
        if (inputs.size() != 1)
            throw UsageError("give one scene file, or mesh files, not both");
        RunReport::current().addInput(inputs[0]);
        return readScene(inputs[0]);
    }
    return sceneFromMeshFiles(inputs);
}

void checkOutputPath(const std::string& output, const std::vector<std::string>& inputs,
                     const std::string& option) {
    namespace fs = std::filesystem;
    if (output == "-")
        throw UsageError(option + " -: this output cannot go to standard output; name a file");
    fs::path p(output);
    if (!p.has_filename()) p = p.parent_path(); // "DIR/"
    const fs::path parent = p.has_parent_path() ? p.parent_path() : fs::path(".");
    std::error_code ec;
    if (!fs::is_directory(parent, ec))
        throw InputError(option + " " + output + ": folder " + parent.string() +
                         " does not exist");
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
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "plan: %d x %d x %d voxels of %.4g x %.4g x %.4g mm (%.3g in the bounding "
                  "box), about %.3g surface voxels, about %.0f MB",
                  plan.dims.x, plan.dims.y, plan.dims.z, voxel.x, voxel.y, voxel.z,
                  plan.boundingBoxVoxels, plan.estimatedSurfaceVoxels,
                  plan.estimatedBytes / 1e6);
    return buf;
}

std::string volumeSummary(const SurfaceVolume& v) {
    std::string s;
    char buf[512];
    const glm::dvec3 size = glm::dvec3(v.dims) * v.voxelSize;
    std::snprintf(buf, sizeof buf,
                  "print: %.2f x %.2f x %.2f mm from (%.3f, %.3f, %.3f) mm\n"
                  "grid:  %d x %d x %d voxels of %.4g x %.4g x %.4g mm (%.4g in the bounding "
                  "box)\n",
                  size.x, size.y, size.z, v.originMm.x, v.originMm.y, v.originMm.z, v.dims.x,
                  v.dims.y, v.dims.z, v.voxelSize.x, v.voxelSize.y, v.voxelSize.z,
                  double(v.dims.x) * v.dims.y * v.dims.z);
    s += buf;
    uint64_t owned = 0, surface = 0;
    s += "objects:\n";
    for (const auto& o : v.objects) {
        std::snprintf(buf, sizeof buf, "  %3d  %-32s priority %3d  %12llu voxels  %10llu surface%s\n",
                      o.id, o.name.c_str(), o.priority,
                      static_cast<unsigned long long>(o.ownedVoxels),
                      static_cast<unsigned long long>(o.surfaceVoxels),
                      o.hasSolidGrid ? "  (solid grid)" : "");
        s += buf;
        owned += o.ownedVoxels;
        surface += o.surfaceVoxels;
    }
    std::snprintf(buf, sizeof buf, "total: %llu owned voxels, %llu surface voxels\n",
                  static_cast<unsigned long long>(owned),
                  static_cast<unsigned long long>(surface));
    s += buf;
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

} // namespace cli
} // namespace metamer
