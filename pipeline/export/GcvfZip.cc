// The .gcvf container's writer (GcvfZip.h): minizip, entries stored with a fixed time and
// mode, so that the archive's bytes are a function of the entry names and contents alone.
#include "GcvfZip.h"

#include <metamer/core/Error.h>

#include <minizip/zip.h>
#include <zlib.h>

#include <cerrno>
#include <cstring>
#include <limits>

namespace metamer {
namespace detail {

namespace {

std::string systemError() {
    return errno ? std::string(": ") + std::strerror(errno) : std::string();
}

} // namespace

GcvfZip::GcvfZip(const std::string& path, const std::string& what) : mPath(path), mWhat(what) {
    errno = 0;
    mZip = zipOpen64(path.c_str(), APPEND_STATUS_CREATE);
    if (!mZip) throw Error(what + ": cannot create " + path + systemError());
}

GcvfZip::~GcvfZip() {
    // An archive not closed is incomplete: close the file without a central directory; the
    // caller's temporary output removes it.
    if (mZip) zipClose(static_cast<zipFile>(mZip), nullptr);
}

void GcvfZip::add(const std::string& name, const void* bytes, size_t size) {
    if (!mZip) throw Error(mWhat + ": the archive is closed");
    zip_fileinfo info{};
    // 2000-01-01 12:00 (the DOS date the entries always carry), mode 0644 for Unix readers.
    info.tmz_date.tm_year = 2000;
    info.tmz_date.tm_mon = 0;
    info.tmz_date.tm_mday = 1;
    info.tmz_date.tm_hour = 12;
    info.external_fa = uLong(0100644) << 16;
    const zipFile zip = static_cast<zipFile>(mZip);
    // Stored, raw (the CRC and size are given at the end), made by Unix (3) so that the mode
    // applies; UTF-8 names (general purpose bit 11). Zip64 records are written where an
    // offset or size needs them.
    const uLong crc = crc32_z(0L, static_cast<const Bytef*>(bytes), size);
    errno = 0;
    int err = zipOpenNewFileInZip4_64(zip, name.c_str(), &info, nullptr, 0, nullptr, 0, nullptr,
                                      0 /*stored*/, 0, 1 /*raw*/, -MAX_WBITS, DEF_MEM_LEVEL,
                                      Z_DEFAULT_STRATEGY, nullptr, 0, (3 << 8) | 20, 1 << 11,
                                      size >= 0xffffffffu ? 1 : 0);
    const auto* p = static_cast<const char*>(bytes);
    for (size_t done = 0; err == ZIP_OK && done < size;) {
        const unsigned chunk = unsigned(std::min<size_t>(size - done, 1u << 30));
        err = zipWriteInFileInZip(zip, p + done, chunk);
        done += chunk;
    }
    if (err == ZIP_OK) err = zipCloseFileInZipRaw64(zip, ZPOS64_T(size), crc);
    if (err != ZIP_OK)
        throw Error(mWhat + ": cannot write " + name + " to " + mPath + systemError());
}

void GcvfZip::close() {
    if (!mZip) return;
    const zipFile zip = static_cast<zipFile>(mZip);
    mZip = nullptr;
    errno = 0;
    if (zipClose(zip, nullptr) != ZIP_OK)
        throw Error(mWhat + ": cannot finish " + mPath + systemError());
}

} // namespace detail
} // namespace metamer
