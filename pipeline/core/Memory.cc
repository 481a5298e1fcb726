#include <metamer/core/Memory.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include <sys/resource.h>

#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>

namespace metamer {

namespace {
uint64_t readKb(const char* file, const std::string& key) {
    std::ifstream in(file);
    std::string name;
    uint64_t kb = 0;
    std::string unit;
    while (in >> name) {
        if (name == key) {
            in >> kb;
            return kb * 1024;
        }
        std::getline(in, unit);
    }
    return 0;
}
} // namespace

uint64_t peakRssBytes() {
    return readKb("/proc/self/status", "VmHWM:");
}
uint64_t availableMemoryBytes() {
    uint64_t bytes = readKb("/proc/meminfo", "MemAvailable:");
    // A cgroup's limit (cgroup v2, e.g. a Slurm task or a container).
    {
        std::ifstream maxFile("/sys/fs/cgroup/memory.max"),
            currentFile("/sys/fs/cgroup/memory.current");
        std::string max;
        uint64_t current = 0;
        if (maxFile >> max && max != "max" && currentFile >> current) {
            const uint64_t limit = std::strtoull(max.c_str(), nullptr, 10);
            bytes = std::min(bytes, limit > current ? limit - current : 0);
        }
    }
    // An address-space cap (ulimit -v): what is left of it, less the stacks the thread pool
    // will map (a worker that cannot get its stack ends the process).
    struct rlimit as {};
    if (getrlimit(RLIMIT_AS, &as) == 0 && as.rlim_cur != RLIM_INFINITY) {
        struct rlimit stack {};
        const uint64_t stackBytes =
            getrlimit(RLIMIT_STACK, &stack) == 0 && stack.rlim_cur != RLIM_INFINITY
                ? uint64_t(stack.rlim_cur)
                : uint64_t(8) << 20;
        const uint64_t mapped = readKb("/proc/self/status", "VmSize:");
        const uint64_t threads = std::thread::hardware_concurrency() + 2;
        const uint64_t reserved = mapped + threads * stackBytes;
        bytes = std::min(bytes,
                         uint64_t(as.rlim_cur) > reserved ? uint64_t(as.rlim_cur) - reserved : 0);
    }
    return bytes;
}

std::string bytesText(double bytes) {
    if (bytes >= 1e9) return fmt::format("{:.2f} GB", bytes / 1e9);
    return fmt::format("{:.0f} MB", std::max(1.0, std::ceil(bytes / 1e6)));
}

} // namespace metamer
