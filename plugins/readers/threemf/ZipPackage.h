/// @file ZipPackage.h
/// @brief Reading the parts of a zip package (3MF's OPC container) with limits against
/// truncated archives and zip bombs.
#pragma once

#include <cstdint>
#include <string>

struct zip;

namespace metamer {
namespace threemf {

/// Limits on what one archive may expand to. An entry is refused if its size exceeds
/// maxEntryBytes, or if it is larger than ratioFloorBytes and expands more than maxRatio times
/// its compressed size (real model XML compresses 5–30×; zip bombs 1000× and more); the sum
/// over all entries read may not exceed maxTotalBytes. Sizes are checked again while reading,
/// so an entry whose header lies about its size is refused too.
struct ZipLimits {
    uint64_t maxEntryBytes = uint64_t(2) << 30;
    uint64_t maxTotalBytes = uint64_t(4) << 30;
    uint64_t ratioFloorBytes = uint64_t(16) << 20;
    double maxRatio = 200.0;
};

/// A zip archive opened read-only; every error is an InputError naming the file.
class ZipPackage {
public:
    ZipPackage(const std::string& path, ZipLimits limits = {});
    ~ZipPackage();
    ZipPackage(const ZipPackage&) = delete;
    ZipPackage& operator=(const ZipPackage&) = delete;

    /// The archive's entry name for an OPC part name ("/3D/3dmodel.model" → "3D/3dmodel.model"),
    /// matched exactly, else ASCII case-insensitively (OPC part names are case-insensitive).
    /// Empty if there is no such entry.
    std::string find(const std::string& partName) const;
    /// The whole entry, within the limits.
    std::string read(const std::string& entryName);

private:
    std::string mPath;
    ZipLimits mLimits;
    zip* mZip = nullptr;
    uint64_t mTotal = 0;
};

} // namespace threemf
} // namespace metamer
