/// @file Memory.h
/// @brief Process memory figures for run reports and for refusing impossible work up front.
#pragma once

#include <cstdint>
#include <string>

namespace metamer {

/// Peak resident set size of this process so far, in bytes (VmHWM).
uint64_t peakRssBytes();
/// Memory a run may still use, in bytes: MemAvailable, within a cgroup v2 memory.max and an
/// address-space cap (ulimit -v, less the thread pool's stacks), whichever is least.
uint64_t availableMemoryBytes();

/// A byte count for messages: "1.23 GB", or "456 MB" below 1 GB (at least "1 MB").
std::string bytesText(double bytes);

} // namespace metamer
