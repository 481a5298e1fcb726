/// @file ShardPlan.h
/// @brief Splitting a print into independent shards for an existing scheduler (a Slurm job
/// array, GNU parallel; docs/shards.md): `metamer print --dry-run --shards K [--sbatch FILE]`.
///
/// Shards are cut at multiples of the halftoner's restart band (HalftoneOptions::
/// restartSlices), where error diffusion starts afresh, so a shard computes no slice of
/// another's and its layers are those of a single run. Each shard's cost is planPrint's for
/// its range.
#pragma once

#include <metamer/print/Print.h>

#include <string>
#include <vector>

namespace metamer {

struct ShardPlan {
    int32_t zBegin = 0, zEnd = 0; ///< the shard's slices: --slices zBegin:zEnd
    PrintPlan plan;               ///< planPrint for that range
};

/// K shards of the print's slices, as even as the bands allow (settings' own zBegin/zEnd are
/// ignored). Throws UsageError if K < 1 or the print has fewer bands than K, and what
/// planPrint throws.
std::vector<ShardPlan> planShards(const std::vector<VoxelizeObject>& objects,
                                  const PrintSettings& settings, int32_t shards);

/// The shards as a table: one line per shard, "INDEX A:B SECONDS PEAK OUTPUT" under a header,
/// so scripts can take the ranges from the second column (awk '$1 ~ /^[0-9]+$/ {print $2}').
std::string shardTable(const std::vector<ShardPlan>& shards);

/// What an sbatch script runs.
struct SbatchJob {
    std::string directory;  ///< absolute; the tasks run there (#SBATCH --chdir)
    std::string command;    ///< the print command, shell-quoted, without --slices / -o
    std::string partPrefix; ///< parts are PREFIX<task>.gcvf, or PREFIX<task>/ when !zip
    bool zip = true;
    std::string output; ///< the merged job, for the merge line in the comment
    int cpusPerTask = 1;
};

/// A bash script for `sbatch`: a job array of one task per shard (--array=0-(K−1),
/// --requeue, memory and time from the shard plans with a margin); each task removes what a
/// killed earlier run of it left and runs the print of its slices, which writes its part
/// atomically (a temporary, renamed at the end).
std::string sbatchScript(const std::vector<ShardPlan>& shards, const SbatchJob& job);

} // namespace metamer
