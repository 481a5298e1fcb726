/// @file Png.h
/// @brief Internal: 8-bit RGBA PNG files for material slices and GrabCAD layers (OpenImageIO).
///
/// Always colour type 6 (RGBA, 8 bits per channel), never a palette: GrabCAD Voxel Print rejects
/// palette PNGs, and the material colours need exact bytes. Alpha is unassociated on write and
/// on read (OIIO would otherwise divide/multiply RGB by A). No time stamp is written, so equal
/// pixels give equal bytes.
#pragma once

#include "IndexedPngEncoder.h"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace metamer {
namespace detail {

/// Writes width × height RGBA pixels (row 0 first, 4 bytes per pixel) to path. zlib level 0..9.
/// Throws Error naming `what` and the path on failure.
void writeRgbaPng(const std::string& path, int width, int height, const uint8_t* rgba,
                  int compressionLevel, const std::string& what);

/// The PNG's IHDR fields, read from the file's first bytes (independent of any decoder).
struct PngHeader {
    int width = 0, height = 0;
    int bitDepth = 0;
    int colorType = 0; ///< 6 = RGBA, 3 = palette, 2 = RGB, ...
};
/// Throws InputError naming `what` if path is missing or not a PNG.
PngHeader readPngHeader(const std::string& path, const std::string& what);

/// Reads an 8-bit RGBA PNG of exactly width × height into rgba (4 bytes per pixel). Throws
/// InputError naming `what`, the path and the problem (missing, wrong size, not 8-bit RGBA).
void readRgbaPng(const std::string& path, int width, int height, uint8_t* rgba,
                 const std::string& what);

/// Writes bytes to path (a staging file); throws Error naming `what` on failure.
void writeFileBytes(const std::string& path, const std::vector<uint8_t>& bytes,
                    const std::string& what);

/// Packs RGBA bytes into one 32-bit key (r in the low byte), as used by the colour tables.
inline uint32_t packRgba(const uint8_t* p) {
    return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
}

} // namespace detail
} // namespace metamer
