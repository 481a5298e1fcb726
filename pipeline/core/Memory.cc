#include <metamer/core/Memory.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include <fstream>
#include <string>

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

uint64_t peakRssBytes() { return readKb("/proc/self/status", "VmHWM:"); }
uint64_t availableMemoryBytes() { return readKb("/proc/meminfo", "MemAvailable:"); }

std::string bytesText(double bytes) {
    if (bytes >= 1e9) return fmt::format("{:.2f} GB", bytes / 1e9);
    return fmt::format("{:.0f} MB", std::max(1.0, std::ceil(bytes / 1e6)));
}

} // namespace metamer
