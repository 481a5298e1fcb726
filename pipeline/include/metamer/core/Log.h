/// @file Log.h
/// @brief Human messages on stderr, filtered by the verbosity the user chose (-q, default, -v).
#pragma once

#include <string>

namespace metamer {

enum class Verbosity { Quiet = 0, Normal = 1, Verbose = 2 };

/// Sets the process-wide verbosity (the CLI does this once from -q / -v).
void setVerbosity(Verbosity v);
Verbosity verbosity();

/// "metamer: warning: ..." unless quiet.
void logWarning(const std::string& message);
/// A line of normal output (summaries) unless quiet.
void logInfo(const std::string& message);
/// Per-stage timings and details, only with -v.
void logVerbose(const std::string& message);

/// "1.23 s distance (4.56 ns per bounding-box voxel)": the timing line every stage reports.
std::string stageTiming(const std::string& stage, double seconds, double boundingBoxVoxels);

} // namespace metamer
