// metamer print: meshes or a scene → a GrabCAD Voxel Print job, the whole chain in one process.
#include "Cli.h"
#include "Tools.h"

#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/core/RunReport.h>
#include <metamer/io/TextureSampler.h>
#include <metamer/print/Print.h>
#include <metamer/voxelize/SceneObjects.h>

#include <cstdio>
#include <filesystem>

namespace metamer {
namespace cli {

namespace {

namespace fs = std::filesystem;

/// A job is a .gcvf file, or a folder of layer PNGs when the output ends in '/' or is a folder.
bool zipOutput(const std::string& output) {
    if (!output.empty() && output.back() == '/') return false;
    if (fs::is_directory(output)) return false;
    if (fs::path(output).extension() != ".gcvf")
        throw UsageError("--output " + output + ": give a job.gcvf file or a DIR/ for the layer "
                         "images");
    return true;
}

int runPrint(const Args& args) {
    // Phase 1: everything the command line says is checked before any work starts.
    const std::string output = args.get("output");
    const bool dryRun = args.has("dry-run");
    if (!dryRun) checkOutputPath(output, args.positional());
    PrintSettings settings;
    settings.gcvf = gcvfSettings(args, zipOutput(output));
    settings.halftone = halftoneSettings(args);
    settings.printer = printerSettings(args);
    if (args.has("profile")) settings.profile = args.get("profile");
    if (args.has("slices"))
        std::tie(settings.zBegin, settings.zEnd) = parseSliceRange(args.get("slices"));
    SceneOverrides overrides = sceneOverrides(args);
    const Scene scene = sceneFromInputs(args.positional());
    std::vector<std::string> inputs;
    for (const auto& o : scene.objects) inputs.push_back(o.mesh);
    if (!settings.profile.empty()) inputs.push_back(settings.profile);
    if (!dryRun) checkOutputPath(output, inputs);

    // Phase 2: the work.
    LoadedScene loaded;
    {
        StageTimer timer("read");
        loaded = loadScene(scene, overrides);
    }
    for (const auto& in : loaded.inputs) RunReport::current().addInput(in);
    settings.voxelize.voxelSize = loaded.voxel;
    if (dryRun) {
        const PrintPlan plan = planPrint(loaded.objects, settings);
        std::fputs(plan.summary().c_str(), stdout);
        return 0;
    }
    TextureSampler textures;
    const PrintResult result =
        print(loaded.objects, settings, textures, output, args.outputCommandLine());
    RunReport::current().addOutput(output);
    const PrintPlan& plan = result.plan;
    RunReport::current().setCount("bounding_box_voxels",
                                  uint64_t(plan.voxelize.boundingBoxVoxels));
    RunReport::current().setCount("layers", uint64_t(plan.gcvf.layers));
    RunReport::current().setCount("objects", uint64_t(loaded.objects.size()));
    if (verbosity() >= Verbosity::Normal) {
        std::string s = "print: " + output + ": " + std::to_string(plan.gcvf.layers) +
                        " layers of " + std::to_string(plan.gcvf.width) + " × " +
                        std::to_string(plan.gcvf.height) + "; first layer after " +
                        formatNumber(result.secondsToFirstSlice) + " s\n";
        for (size_t m = 1; m < result.materialVoxels.size(); ++m)
            s += "  " + settings.printer.materials[m - 1].name + ": " +
                 std::to_string(result.materialVoxels[m]) + " voxels\n";
        std::fputs(s.c_str(), stderr);
    }
    return 0;
}

} // namespace

ToolSpec printTool() {
    ToolSpec t;
    t.name = "print";
    t.summary = "meshes or a scene → a GrabCAD Voxel Print job, streamed in one process";
    t.synopsis = "[options] MESH...|SCENE.json -o job.gcvf|DIR/";
    t.description =
        "Runs the whole chain — voxelize, slab reader and distance, colour separation of the "
        "surface, layered halftoning and white → clear, GrabCAD export — in one process, slice "
        "by slice, with the stages pipelined across threads and no intermediate files. The "
        "layer images are byte-identical to chaining `metamer voxelize`, `separate`, "
        "`halftone` and `export` with the same options. Memory grows with the surface, not "
        "with the bounding box.\n"
        "\n"
        "--slices A:B produces layers A..B−1 of the job only (named from 0), identical to the "
        "same layers of a full run, so a scheduler can shard one job over machines and "
        "concatenate the layers in order. --dry-run prints the plan (voxel counts, slices, "
        "estimated time, memory and output size) and refuses what will not fit. An "
        "interrupted run leaves no output.";
    t.options = {
        {"output", 'o', "job.gcvf|DIR/",
         "The printer job: a zipped .gcvf, or a folder of layer PNGs with ConfigFile.xml "
         "(written atomically)."},
        profileOption(),
        {"slices", 0, "A:B", "Produce only slices A to B−1 (same layers as a full run)."},
        {"dry-run", 0, "", "Print the plan and stop; refuse what will not fit."},
    };
    for (const auto& o : sceneOptions()) t.options.push_back(o);
    for (const auto& o : halftoneOptions()) t.options.push_back(o);
    for (const auto& o : exportOptions()) t.options.push_back(o);
    t.minPositional = 1;
    t.maxPositional = SIZE_MAX;
    t.run = runPrint;
    return t;
}

static const ToolRegistration sRegistration(70, printTool);

} // namespace cli
} // namespace metamer
