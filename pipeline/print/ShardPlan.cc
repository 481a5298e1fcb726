// Shards for a scheduler: ranges at band multiples, planPrint per range, the sbatch script.
#include <metamer/core/Error.h>
#include <metamer/core/Memory.h>
#include <metamer/print/ShardPlan.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace metamer {

namespace {} // namespace

std::vector<ShardPlan> planShards(const std::vector<VoxelizeObject>& objects,
                                  const PrintSettings& settings, int32_t shards) {
    if (shards < 1) throw UsageError("a job has at least 1 shard");
    PrintSettings whole = settings;
    whole.zBegin = 0;
    whole.zEnd = INT32_MAX;
    const int32_t slices = planPrint(objects, whole).voxelize.dims.z;
    const int32_t band = settings.halftone.restartSlices;
    if (band < 1) throw UsageError("the halftoner's restart band must be at least 1");
    const int64_t bands = (int64_t(slices) + band - 1) / band;
    if (shards > bands)
        throw UsageError(std::to_string(shards) + " shards: the print has " +
                         std::to_string(slices) + " slices, " + std::to_string(bands) +
                         " bands of " + std::to_string(band) +
                         " (the halftoner's restart band, where shards can start), so at most " +
                         std::to_string(bands) + " shards");
    std::vector<ShardPlan> out;
    for (int32_t i = 0; i < shards; ++i) {
        ShardPlan s;
        s.zBegin = int32_t(bands * i / shards) * band;
        s.zEnd = std::min<int64_t>(slices, bands * (i + 1) / shards * band);
        PrintSettings part = settings;
        part.zBegin = s.zBegin;
        part.zEnd = s.zEnd;
        s.plan = planPrint(objects, part);
        // Independent: the shard computes from its own first slice, nothing of its neighbour.
        if (s.plan.streamBegin != s.zBegin)
            throw Error("shard " + std::to_string(i) + " would start computing at slice " +
                        std::to_string(s.plan.streamBegin) + ", not its first " +
                        std::to_string(s.zBegin));
        out.push_back(s);
    }
    return out;
}

std::string shardTable(const std::vector<ShardPlan>& shards) {
    const int32_t slices = shards.empty() ? 0 : shards.back().plan.voxelize.dims.z;
    std::string s = fmt::format("shards: {} of {} slices, cut at the halftoner's restart bands\n"
                                "  shard  slices         est. time  peak memory  output\n",
                                shards.size(), slices);
    for (size_t i = 0; i < shards.size(); ++i) {
        const PrintPlan& p = shards[i].plan;
        const std::string range =
            std::to_string(shards[i].zBegin) + ":" + std::to_string(shards[i].zEnd);
        s += fmt::format("  {:<5}  {:<13}  {:7.0f} s  {:>11}  {}\n", i, range,
                         std::ceil(p.estimatedSeconds), bytesText(p.estimatedPeakBytes),
                         bytesText(p.estimatedOutputBytes));
    }
    return s;
}

std::string sbatchScript(const std::vector<ShardPlan>& shards, const SbatchJob& job) {
    if (shards.empty()) throw UsageError("no shards to write an sbatch script for");
    double seconds = 0, peak = 0;
    for (const ShardPlan& s : shards) {
        seconds = std::max(seconds, s.plan.estimatedSeconds);
        peak = std::max(peak, s.plan.estimatedPeakBytes);
    }
    // Margins: the plan's estimates are from this machine's cores and measured per-voxel
    // costs; a task over its --mem or --time is killed, so ask for more.
    const long long memoryMb = std::llround(std::ceil(peak * 1.5 / 1e6)) + 256;
    const long long minutes = std::max(10LL, std::llround(std::ceil(seconds * 4.0 / 60.0)));
    std::string ranges;
    for (const ShardPlan& s : shards)
        ranges += " " + std::to_string(s.zBegin) + ":" + std::to_string(s.zEnd);
    const std::string ext = job.zip ? ".gcvf" : "";
    const std::string part = job.partPrefix + "$id" + ext;
    std::string s;
    s += "#!/bin/bash\n";
    s += "# A Slurm job array: one metamer print shard per task, written by\n";
    s += "# `metamer print --dry-run --shards " + std::to_string(shards.size()) + " --sbatch`.\n";
    s += "# Submit it:     sbatch --wait THIS_SCRIPT\n";
    s +=
        "# then merge:    metamer merge " + job.partPrefix + "*" + ext + " -o " + job.output + "\n";
    s += "# A task that is killed is requeued (--requeue) and runs its shard again; running one\n";
    s += "# task again (sbatch --array=N THIS_SCRIPT) repairs a lost or damaged part.\n";
    s += "#SBATCH --job-name=metamer-print\n";
    s += "#SBATCH --array=0-" + std::to_string(shards.size() - 1) + "\n";
    s += "#SBATCH --requeue\n";
    s += "#SBATCH --chdir=" + job.directory + "\n";
    s += "#SBATCH --cpus-per-task=" + std::to_string(job.cpusPerTask) + "\n";
    s += "#SBATCH --mem=" + std::to_string(memoryMb) + "M\n";
    s += "#SBATCH --time=" + std::to_string(minutes) + "\n";
    s += "set -euo pipefail\n";
    s += "ranges=(" + ranges + " )\n";
    s += "id=${SLURM_ARRAY_TASK_ID:?run this script with sbatch: it is a job array}\n";
    s += "part=\"" + part + "\"\n";
    s +=
        "# What a killed earlier run of this task left: metamer's temporary (.NAME.partial-PID).\n";
    s += "rm -rf -- \"$(dirname \"$part\")/.$(basename \"$part\").partial-\"*\n";
    s += "# metamer print writes the part under a temporary name and renames it when complete.\n";
    s += job.command +
         " --threads \"${SLURM_CPUS_PER_TASK:-1}\" --slices \"${ranges[$id]}\" -o \"$part" +
         (job.zip ? "" : "/") + "\"\n";
    return s;
}

} // namespace metamer
