// Shared by the libFuzzer harnesses: the readers take paths, so each input is written to a
// file in a private folder of /dev/shm (or the temporary folder) first.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <unistd.h>

namespace metamer {
namespace fuzz {

inline std::string inputPath(const char* extension) {
    static const std::string dir = [] {
        const std::string base = std::filesystem::exists("/dev/shm") ? "/dev/shm" : "/tmp";
        std::string t = base + "/metamer-fuzz-XXXXXX";
        if (!::mkdtemp(t.data())) std::abort();
        return t;
    }();
    return dir + "/input" + extension;
}

inline std::string writeInput(const uint8_t* data, size_t size, const char* extension) {
    const std::string path = inputPath(extension);
    FILE* f = std::fopen(path.c_str(), "wb");
    if (!f || std::fwrite(data, 1, size, f) != size || std::fclose(f) != 0) std::abort();
    return path;
}

} // namespace fuzz
} // namespace metamer
