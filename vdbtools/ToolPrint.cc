// metamer print: meshes or a scene → a GrabCAD Voxel Print job, the whole chain in one process.
#include "Cli.h"
#include "Tools.h"

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/core/RunReport.h>
#include <metamer/io/TextureSampler.h>
#include <metamer/print/JobIdentity.h>
#include <metamer/print/Print.h>
#include <metamer/print/ShardPlan.h>
#include <metamer/voxelize/SceneObjects.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

namespace metamer {
namespace cli {

namespace {

namespace fs = std::filesystem;

/// Options that say which part of the job to make or where to put it, not what the job is:
/// left out of its identity and of the command line its manifest records, so that every
/// shard and a single run record the same (docs/shards.md).
const std::vector<std::string> kNotJobOptions = {"output", "slices", "dry-run", "shards", "sbatch"};

/// The job's identity: its input files' bytes and the options that change the output.
std::string identityOf(const Args& args, const Scene& scene, const LoadedScene& loaded) {
    std::vector<std::string> files = jobInputFiles(scene, loaded);
    std::vector<std::pair<std::string, std::string>> options = args.outputOptions(kNotJobOptions);
    // File options count by content, not path.
    for (const char* name : {"profile", "printer"})
        for (auto& [option, value] : options)
            if (option == name) {
                files.push_back(value);
                value = "(file " + std::to_string(files.size()) + ")";
            }
    return jobIdentity(files, options);
}

/// --dry-run --shards K [--sbatch FILE].
void planShardsForScheduler(const Args& args, const std::vector<VoxelizeObject>& objects,
                            const PrintSettings& settings, const std::string& output) {
    const std::vector<ShardPlan> shards = planShards(objects, settings, args.integer("shards"));
    std::fputs(shardTable(shards).c_str(), stdout);
    if (!args.has("sbatch")) return;
    SbatchJob job;
    job.directory = fs::absolute(fs::current_path()).string();
    const std::string self = fs::read_symlink("/proc/self/exe").string();
    std::string command = args.outputCommandLine(kNotJobOptions);
    command = "'" + self + "'" + command.substr(std::string("metamer").size());
    job.command = command;
    const fs::path out(output.back() == '/' ? output.substr(0, output.size() - 1) : output);
    job.zip = settings.gcvf.zip;
    job.partPrefix = (out.parent_path() / "part-").string();
    job.output = output;
    job.cpusPerTask = int(std::min(8u, std::max(1u, std::thread::hardware_concurrency())));
    const std::string script = sbatchScript(shards, job);
    const std::string path = args.get("sbatch");
    AtomicOutput file(path);
    {
        std::ofstream f(file.tempPath(), std::ios::binary);
        f << script;
        f.close();
        if (!f) throw InputError("print: cannot write " + path);
    }
    fs::permissions(file.tempPath(), fs::perms::owner_exec | fs::perms::group_exec,
                    fs::perm_options::add);
    file.commit();
    std::fprintf(stderr, "print: wrote %s (sbatch %s, then metamer merge %s*%s -o %s)\n",
                 path.c_str(), path.c_str(), job.partPrefix.c_str(), job.zip ? ".gcvf" : "/",
                 output.c_str());
}

int runPrintJob(const Args& args) {
    // Phase 1: everything the command line says is checked before any work starts.
    const std::string output = args.get("output");
    const bool dryRun = args.has("dry-run");
    if (!dryRun) checkOutputPath(output, args.positional());
    PrintSettings settings;
    settings.printer = printerSettings(args);
    settings.gcvf = gcvfSettings(args, !isFolderOutput(output, ".gcvf"), settings.printer);
    settings.halftone = halftoneSettings(args);
    if (args.has("profile")) settings.profile = args.get("profile");
    if (args.has("slices"))
        std::tie(settings.zBegin, settings.zEnd) = parseSliceRange(args.get("slices"));
    if (args.has("shards") && (!dryRun || args.has("slices")))
        throw UsageError("--shards plans shards: give it with --dry-run and without --slices");
    if (args.has("sbatch") && !args.has("shards"))
        throw UsageError("--sbatch writes the script of --shards K: give both");
    if (args.has("sbatch")) checkOutputPath(args.get("sbatch"), args.positional(), "--sbatch");
    SceneOverrides overrides = sceneOverrides(args);
    const Scene scene = sceneFromInputs(args.positional());
    // Without --voxel or a scene voxel, the printer's own.
    if (!overrides.voxel && !scene.voxel) overrides.voxel = settings.printer.voxelSize;
    std::vector<std::string> inputs;
    for (const auto& o : scene.objects)
        inputs.push_back(o.mesh);
    if (!settings.profile.empty()) inputs.push_back(settings.profile);
    if (!dryRun) checkOutputPath(output, inputs);

    // Phase 2: the work.
    LoadedScene loaded;
    {
        StageTimer timer("read");
        loaded = loadScene(scene, overrides);
    }
    for (const auto& in : loaded.inputs)
        RunReport::current().addInput(in);
    settings.voxelize.voxelSize = loaded.voxel;
    if (dryRun && args.has("shards")) {
        planShardsForScheduler(args, loaded.objects, settings, output);
        return 0;
    }
    if (dryRun) {
        const PrintPlan plan = planPrint(loaded.objects, settings);
        std::fputs(plan.summary().c_str(), stdout);
        return 0;
    }
    settings.gcvf.job.identity = identityOf(args, scene, loaded);
    TextureSampler textures;
    const PrintResult result =
        print(loaded.objects, settings, textures, output, args.outputCommandLine(kNotJobOptions));
    RunReport::current().addOutput(output);
    const PrintPlan& plan = result.plan;
    RunReport::current().setCount("bounding_box_voxels", uint64_t(plan.voxelize.boundingBoxVoxels));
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

int runPrint(const Args& args) {
    return withMemoryRemedy([&] { return runPrintJob(args); });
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
        "--slices A:B makes the part of the job that slices A..B−1 give: the job's own "
        "layers, under their names in the job, byte-identical to a single run's, with a "
        "record of the part and of the job's identity (a hash of the input files and the "
        "options that change the output) in manifest.json. `metamer merge` joins the parts "
        "into the job a single run writes. --dry-run prints the plan (voxel counts, slices, "
        "estimated time, memory and output size) and refuses what will not fit; with "
        "--shards K it prints K shards cut at the halftoner's restart bands, each with its "
        "estimate, and --sbatch FILE writes a Slurm job-array script that runs them "
        "(docs/shards.md). An interrupted run leaves no output.";
    t.options = {
        {"output", 'o', "job.gcvf|DIR/",
         "The printer job: a zipped .gcvf, or a folder of layer PNGs with ConfigFile.xml "
         "(written atomically)."},
        profileOption(),
        {"slices", 0, "A:B",
         "Produce only the part of the job that slices A to B−1 give (the same layers, under "
         "the same names, as a full run), to be joined by `metamer merge`."},
        {"dry-run", 0, "", "Print the plan and stop; refuse what will not fit."},
        {"shards", 0, "K",
         "With --dry-run: split the job into K shards at the halftoner's restart bands and "
         "print each one's --slices range, estimated time, peak memory and output size."},
        {"sbatch", 0, "FILE",
         "With --shards: write a Slurm sbatch script running the shards as a job array "
         "(--requeue), each task's part as part-<task>.gcvf (or part-<task>/) beside the "
         "output."},
    };
    for (const auto& o : sceneOptions())
        t.options.push_back(o);
    for (const auto& o : halftoneOptions())
        t.options.push_back(o);
    for (const auto& o : exportOptions())
        t.options.push_back(o);
    t.minPositional = 1;
    t.maxPositional = SIZE_MAX;
    t.run = runPrint;
    return t;
}

static const ToolRegistration sRegistration(70, printTool);

} // namespace cli
} // namespace metamer
