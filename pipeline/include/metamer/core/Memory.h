/// @file Memory.h
/// @brief Process memory figures for run reports and for refusing impossible work up front.
#pragma once

#include <cstdint>

namespace metamer {

/// Peak resident set size of this process so far, in bytes (VmHWM).
uint64_t peakRssBytes();
/// Physical memory of the machine that a run may use, in bytes (MemAvailable).
uint64_t availableMemoryBytes();

} // namespace metamer
