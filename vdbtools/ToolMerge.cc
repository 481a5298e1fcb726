// metamer merge: the parts of one job (metamer print --slices) → the job a single run writes.
#include "Cli.h"
#include "Tools.h"

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/core/RunReport.h>
#include <metamer/export/GcvfMerge.h>

#include <cstdio>
#include <filesystem>

namespace metamer {
namespace cli {

namespace {

namespace fs = std::filesystem;

int runMerge(const Args& args) {
    const std::string output = args.get("output");
    const bool folder = isFolderOutput(output, ".gcvf");
    // A folder part given as DIR/ is named DIR in messages.
    std::vector<std::string> normalized;
    for (const std::string& p : args.positional())
        normalized.push_back(p.size() > 1 && p.back() == '/' ? p.substr(0, p.size() - 1) : p);
    checkOutputPath(output, normalized);
    for (const auto& in : normalized)
        RunReport::current().addInput(in);
    const GcvfMergeResult r = mergeGcvf(normalized, output, !folder);
    RunReport::current().addOutput(output);
    RunReport::current().setCount("parts", uint64_t(r.parts));
    RunReport::current().setCount("layers", uint64_t(r.layers));
    if (verbosity() >= Verbosity::Normal)
        std::fprintf(stderr, "merge: %s: %d parts, %d input slices, %d layers (job %.16s)\n",
                     output.c_str(), r.parts, r.inputSlices, r.layers, r.identity.c_str());
    return 0;
}

} // namespace

ToolSpec mergeTool() {
    ToolSpec t;
    t.name = "merge";
    t.summary = "join the shards of a print (metamer print --slices) into one GrabCAD job";
    t.synopsis = "[options] PART.gcvf|PART/... -o job.gcvf|DIR/";
    t.description =
        "Joins the parts that `metamer print --slices A:B` wrote — on Slurm array tasks, GNU "
        "parallel jobs or by hand — into the job a single `metamer print` run writes, byte "
        "for byte: the layer images in order, ConfigFile.xml with the summed material voxel "
        "counts, manifest.json, and the same zip entries. Parts may be .gcvf files or job "
        "folders, given in any order; the output is a .gcvf or, when -o ends in '/', a "
        "folder.\n"
        "\n"
        "Each part records the job's identity (a hash of the input files and every option "
        "that changes the output) and its slice range. Merge refuses, naming the files and "
        "writing nothing, parts that overlap, leave a gap, miss the first or last slices, "
        "come from other inputs or settings, describe another printer geometry, or are "
        "truncated or not metamer jobs. Running the missing or damaged shard again and "
        "merging again repairs the job (docs/shards.md).";
    t.options = {
        {"output", 'o', "job.gcvf|DIR/",
         "The merged job: a .gcvf file, or a folder of layer PNGs with ConfigFile.xml "
         "(written atomically)."},
    };
    t.minPositional = 1;
    t.maxPositional = SIZE_MAX;
    t.run = runMerge;
    return t;
}

static const ToolRegistration sRegistration(75, mergeTool);

} // namespace cli
} // namespace metamer
