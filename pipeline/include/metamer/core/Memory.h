/// @file Memory.h
/// @brief Process memory figures for run reports and for refusing impossible work up front.
#pragma once

#include <cstdint>
#include <string>

namespace metamer {

/// Peak resident set size of this process so far, in bytes (VmHWM).
uint64_t peakRssBytes();
/// Physical memory of the machine that a run may use, in bytes (MemAvailable).
uint64_t availableMemoryBytes();

/// A byte count for messages: "1.23 GB", or "456 MB" below 1 GB (at least "1 MB").
std::string bytesText(double bytes);

} // namespace metamer
