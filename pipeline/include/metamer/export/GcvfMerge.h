/// @file GcvfMerge.h
/// @brief Joining the parts of one GrabCAD Voxel Print job, written apart by `metamer print
/// --slices` (a Slurm array task or a GNU parallel job each), into the job a single run writes:
/// the same bytes, ConfigFile.xml's totals and the zip's entry order and metadata included
/// (docs/shards.md).
///
/// Each part records in its manifest.json a "job" record (GcvfJobPart): the identity hash of
/// the job's inputs and settings, the job's input slice count, the part's input slices [A, B)
/// and its layers [first, end) of the job. Merge refuses, naming the files and writing nothing,
/// parts that are not metamer jobs or are truncated, that describe a different printer
/// geometry, that come from other inputs or settings (another identity), that overlap, or that
/// leave slices out (a gap, or a missing first or last part).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace metamer {

struct GcvfMergeResult {
    int32_t parts = 0;       ///< parts joined
    int32_t layers = 0;      ///< layers of the job (padding included)
    int32_t inputSlices = 0; ///< input slices of the job
    std::string identity;    ///< the job's identity hash
};

/// Joins parts (.gcvf files or job folders, in any order) into output, a .gcvf when zip, else
/// a folder of layer PNGs, written atomically. Throws InputError naming the parts and the
/// problem.
GcvfMergeResult mergeGcvf(const std::vector<std::string>& parts, const std::string& output,
                          bool zip);

} // namespace metamer
