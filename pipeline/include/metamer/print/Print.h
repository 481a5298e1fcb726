/// @file Print.h
/// @brief `metamer print`: the whole chain in one process (docs/design.md §"Data flow") — voxelize
/// → slice stream (distance and payload transfer) → separation of the surface payloads → layered
/// halftoning → GrabCAD export, streamed slice by slice with the stages pipelined across threads.
///
/// The same library calls as the separate tools, in the same order, so the layer images are
/// byte-identical to `voxelize | separate | halftone | export` on the same input (only the
/// manifest's recorded command line differs). Memory: the surface (voxelize's grids until the
/// surface pass is done, then the column lists and payload table, O(N)) plus a few slices of
/// W·H in flight — nothing proportional to the bounding-box volume.
#pragma once

#include <metamer/export/GcvfWriter.h>
#include <metamer/halftone/LayeredHalftoner.h>
#include <metamer/halftone/Printer.h>
#include <metamer/voxelize/Voxelize.h>

#include <cstdint>
#include <string>
#include <vector>

namespace metamer {

class TextureSampler;

struct PrintSettings {
    VoxelizeSettings voxelize;
    std::string profile; ///< ICC DeviceLink; empty = the built-in default profile
    HalftoneOptions halftone;
    Printer printer = defaultPrinter();
    GcvfOptions gcvf;         ///< zip: a .gcvf file, else a folder of layer PNGs
    int32_t zBegin = 0;       ///< first slice of the job to produce (--slices A:B)
    int32_t zEnd = INT32_MAX; ///< one past the last
};

/// What a print will do and cost, known before any voxel is touched (--dry-run).
struct PrintPlan {
    VoxelizePlan voxelize;
    int32_t zBegin = 0, zEnd = 0; ///< slices produced
    int32_t streamBegin = 0;      ///< first slice computed (the halftoner's band start)
    GcvfPlan gcvf;
    double estimatedSeconds = 0; ///< on this machine's cores, from measured per-voxel costs
    double estimatedPeakBytes = 0;
    double estimatedOutputBytes = 0;
    /// Human-readable plan: voxel counts, slices, time, memory, output size.
    std::string summary() const;
};

/// Plans the print; throws InputError with the reason if it will not fit in memory (saying what
/// voxel size would) and UsageError for an impossible slice range or options.
PrintPlan planPrint(const std::vector<VoxelizeObject>& objects, const PrintSettings& settings);

struct PrintResult {
    PrintPlan plan;
    double secondsToFirstSlice = 0;       ///< from the start of print() to the first layer written
    std::vector<uint64_t> materialVoxels; ///< per material index (0 = empty), after export
};

/// Runs the chain and writes the job atomically to output (a .gcvf or a folder). commandLine is
/// recorded in the job's manifest. Stage seconds go to the RunReport (voxelize, surface pass,
/// separate, distance, halftone, export).
PrintResult print(std::vector<VoxelizeObject>& objects, const PrintSettings& settings,
                  TextureSampler& textures, const std::string& output,
                  const std::string& commandLine);

} // namespace metamer
