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

} // namespace metamer
