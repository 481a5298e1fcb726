#include <metamer/core/Log.h>

#include <fmt/format.h>

#include <atomic>
#include <cstdio>
#include <mutex>

namespace metamer {

namespace {
std::atomic<int> sVerbosity{static_cast<int>(Verbosity::Normal)};
std::mutex sLogMutex;

void emit(const std::string& line) {
    const std::lock_guard<std::mutex> lock(sLogMutex);
    std::fputs(line.c_str(), stderr);
    std::fputc('\n', stderr);
}
} // namespace

void setVerbosity(Verbosity v) {
    sVerbosity = static_cast<int>(v);
}
Verbosity verbosity() {
    return static_cast<Verbosity>(sVerbosity.load());
}

void logWarning(const std::string& message) {
    if (verbosity() >= Verbosity::Normal) emit("metamer: warning: " + message);
}
void logInfo(const std::string& message) {
    if (verbosity() >= Verbosity::Normal) emit(message);
}
void logVerbose(const std::string& message) {
    if (verbosity() >= Verbosity::Verbose) emit(message);
}

std::string stageTiming(const std::string& stage, double seconds, double boundingBoxVoxels) {
    return fmt::format("{:.2f} s {} ({:.2f} ns per bounding-box voxel)", seconds, stage,
                       boundingBoxVoxels > 0 ? 1e9 * seconds / boundingBoxVoxels : 0.0);
}

} // namespace metamer
