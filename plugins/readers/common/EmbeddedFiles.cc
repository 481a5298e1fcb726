#include "EmbeddedFiles.h"

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>

#include <OpenImageIO/imageio.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>

namespace metamer {
namespace embedded {

namespace {

namespace fs = std::filesystem;

bool startsWith(const std::string& bytes, const char* signature, size_t n) {
    return bytes.size() >= n && std::memcmp(bytes.data(), signature, n) == 0;
}

std::string imageExtension(const std::string& bytes, const std::string& contentType) {
    if (startsWith(bytes, "\x89PNG\r\n\x1a\n", 8)) return ".png";
    if (startsWith(bytes, "\xff\xd8\xff", 3)) return ".jpg";
    if (contentType == "image/png") return ".png";
    if (contentType == "image/jpeg") return ".jpg";
    return ".img";
}

uint64_t fnv1a(const void* data, size_t n, uint64_t hash = 0xcbf29ce484222325ull) {
    const auto* b = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i)
        hash = (hash ^ b[i]) * 0x100000001b3ull;
    return hash;
}

class Folder {
public:
    static Folder& instance() {
        static Folder sFolder;
        return sFolder;
    }
    ~Folder() {
        std::error_code ec;
        if (!mDir.empty()) fs::remove_all(mDir, ec);
    }

    /// Makes the file `name` with `write(tempPath)` unless it exists; returns its path.
    std::string make(const std::string& name, const std::string& where,
                     const std::function<bool(const std::string&)>& write) {
        std::lock_guard<std::mutex> lock(mMutex);
        std::error_code ec;
        if (mDir.empty()) {
            const fs::path dir = fs::temp_directory_path(ec) /
                                 ("metamer-embedded-" + std::to_string(long(::getpid())));
            if (ec || (fs::create_directories(dir, ec), ec))
                throw InputError(where + "cannot create the folder for embedded textures " +
                                 dir.string() + ": " + ec.message());
            mDir = dir;
        }
        const fs::path path = mDir / name;
        if (fs::exists(path, ec)) return path.string();
        AtomicOutput out(path.string());
        if (!write(out.tempPath()))
            throw InputError(where + "cannot write embedded texture " + path.string());
        out.commit();
        return path.string();
    }

private:
    Folder() = default;
    std::mutex mMutex;
    fs::path mDir;
};

std::string hashName(uint64_t hash, size_t size, const char* ext) {
    char name[64];
    std::snprintf(name, sizeof(name), "%016llx-%zu%s", static_cast<unsigned long long>(hash), size,
                  ext);
    return name;
}

} // namespace

std::string storeImage(const std::string& bytes, const std::string& contentType,
                       const std::string& where) {
    const std::string ext = imageExtension(bytes, contentType);
    const std::string name = hashName(fnv1a(bytes.data(), bytes.size()), bytes.size(), ext.c_str());
    return Folder::instance().make(name, where, [&](const std::string& temp) {
        std::ofstream file(temp, std::ios::binary);
        file.write(bytes.data(), std::streamsize(bytes.size()));
        return bool(file);
    });
}

std::string storePixels(const unsigned char* pixels, int width, int height, int channels,
                        const std::string& where) {
    const size_t size = size_t(width) * size_t(height) * size_t(channels);
    const int shape[3] = {width, height, channels};
    const uint64_t hash = fnv1a(pixels, size, fnv1a(shape, sizeof(shape)));
    return Folder::instance().make(
        hashName(hash, size, ".png"), where, [&](const std::string& temp) {
            // OIIO picks the writer by extension; the temporary is "NAME.png.partial-PID".
            const std::string png = temp + ".png";
            auto out = OIIO::ImageOutput::create(png);
            if (!out) return false;
            OIIO::ImageSpec spec(width, height, channels, OIIO::TypeDesc::UINT8);
            spec.attribute("oiio:UnassociatedAlpha", 1);
            if (!out->open(png, spec) || !out->write_image(OIIO::TypeDesc::UINT8, pixels) ||
                !out->close())
                return false;
            std::error_code ec;
            fs::rename(png, temp, ec);
            return !ec;
        });
}

} // namespace embedded
} // namespace metamer
