// Shared by the libFuzzer harnesses: the readers take paths, so each input is written to a
// file in a private folder of /dev/shm (or the temporary folder) first.
#pragma once

#include <metamer/core/Log.h>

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
        // The readers' warnings (an unknown MTL statement, a missing texture) are not findings;
        // printing one per input would cost most of the time.
        setVerbosity(Verbosity::Quiet);
        const std::string base = std::filesystem::exists("/dev/shm") ? "/dev/shm" : "/tmp";
        std::string t = base + "/metamer-fuzz-XXXXXX";
        if (!::mkdtemp(t.data())) std::abort();
        // Removed when libFuzzer exits normally (a crash leaves it, with the input in it).
        static std::string removeAtExit;
        removeAtExit = t;
        std::atexit([] {
            std::error_code ec;
            std::filesystem::remove_all(removeAtExit, ec);
        });
        return t;
    }();
    return dir + "/input" + extension;
}

/// The private folder of this process.
inline std::string folder() {
    const std::string p = inputPath("");
    return p.substr(0, p.size() - std::string("/input").size());
}

/// Writes size bytes to name in the private folder; returns its path.
inline std::string writeFile(const std::string& name, const uint8_t* data, size_t size) {
    const std::string path = folder() + "/" + name;
    FILE* f = std::fopen(path.c_str(), "wb");
    if (!f || (size > 0 && std::fwrite(data, 1, size, f) != size) || std::fclose(f) != 0)
        std::abort();
    return path;
}

/// Writes the input to "input" + extension in the private folder; returns its path.
inline std::string writeInput(const uint8_t* data, size_t size, const char* extension) {
    return writeFile(std::string("input") + extension, data, size);
}

} // namespace fuzz
} // namespace metamer
