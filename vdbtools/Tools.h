/// @file Tools.h
/// @brief The tools of the metamer command and the option groups they share.
#pragma once

#include "Cli.h"

#include <functional>

#include <metamer/export/GcvfWriter.h>
#include <metamer/halftone/LayeredHalftoner.h>
#include <metamer/halftone/Printer.h>
#include <metamer/io/Scene.h>
#include <metamer/io/SurfaceVolume.h>
#include <metamer/voxelize/SceneObjects.h>

namespace metamer {
namespace cli {

ToolSpec voxelizeTool();
ToolSpec infoTool();
ToolSpec distanceTool();

/// --voxel, --scale, --size, --merge-parts, --missing-texture.
std::vector<OptionSpec> sceneOptions();
SceneOverrides sceneOverrides(const Args& args);
/// Runs work(); a MemoryLimitError from it gets its remedy in this command line's terms
/// ("use --voxel X,Y,Z or a smaller --size").
int withMemoryRemedy(const std::function<int()>& work);

/// One scene file, or one object per mesh file.
Scene sceneFromInputs(const std::vector<std::string>& inputs);

/// Phase-1 checks of an output path, before any work: its folder exists, it is none of the
/// inputs, and it is not "-" unless standardOutput (a VDB file, which goes to standard output
/// once complete: core/AtomicOutput.h).
void checkOutputPath(const std::string& output, const std::vector<std::string>& inputs,
                     const std::string& option = "--output", bool standardOutput = false);

/// Phase-1 check that no two outputs of one run are the same path (each is an (option, path)
/// pair, e.g. {"--output", "a.vdb"}, {"--report", "./a.vdb"}): the second would overwrite the
/// first. Compares absolute, normalised paths, and existing files by identity (links).
void checkDistinctOutputs(const std::vector<std::pair<std::string, std::string>>& outputs);

/// The paragraph of every VDB tool's description on `-` (standard input and output).
std::string pipesParagraph();

/// "A:B" → slices [A, B); either side may be empty (0, the end).
std::pair<int32_t, int32_t> parseSliceRange(const std::string& text);
/// "%g" of a number, for help texts.
std::string formatNumber(double v);

/// --profile (colour separation).
OptionSpec profileOption();
/// --slices A:B (distance, halftone and print).
OptionSpec slicesOption();
/// --near-depth MM (halftone, print, simulate) and its one check: (0, maxMm].
OptionSpec nearDepthOption(double defaultMm);
double nearDepthSetting(const Args& args, double fallbackMm, double maxMm);
/// --near-depth, --threshold, --seed, --printer (halftone and print).
std::vector<OptionSpec> halftoneOptions();
HalftoneOptions halftoneSettings(const Args& args);
Printer printerSettings(const Args& args);
/// --layer (export and print): one of the printer's layer modes; the job's dpi and layer come
/// from the printer description (export/GcvfWriter.h gcvfOptionsFor).
std::vector<OptionSpec> exportOptions();
GcvfOptions gcvfSettings(const Args& args, bool zip, const Printer& printer);

std::string planSummary(const VoxelizePlan& plan, const glm::dvec3& voxel);
/// Objects, voxel counts, bounding box in mm and voxels (for voxelize and info).
std::string volumeSummary(const SurfaceVolume& volume);
void reportVolumeCounts(const SurfaceVolume& volume);

} // namespace cli
} // namespace metamer
