#include "Png.h"

#include <metamer/core/Error.h>

#include <OpenImageIO/imageio.h>

#include <cstdio>
#include <fstream>

namespace metamer {
namespace detail {

void writeFileBytes(const std::string& path, const std::vector<uint8_t>& bytes,
                    const std::string& what) {
    FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) throw Error(what + ": cannot write " + path);
    const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
    if (std::fclose(f) != 0 || !ok) throw Error(what + ": cannot write " + path);
}

void writeRgbaPng(const std::string& path, int width, int height, const uint8_t* rgba,
                  int compressionLevel, const std::string& what) {
    OIIO::ImageSpec spec(width, height, 4, OIIO::TypeDesc::UINT8);
    // Unassociated: OIIO's PNG writer would otherwise "un-premultiply" RGB by A and change the
    // material colours of translucent display RGBA.
    spec.attribute("oiio:UnassociatedAlpha", 1);
    spec.attribute("png:compressionLevel", compressionLevel);
    // No row filter (PNG_FILTER_NONE): material images are index-like, so the Sub/Up/Paeth
    // predictors only add noise; libpng's adaptive choice triples the encoding time and gives
    // larger files here (measured: 45 → 14.5 ns of CPU per pixel at zlib level 1).
    spec.attribute("png:filter", 8);
    auto out = OIIO::ImageOutput::create(path);
    if (!out || !out->open(path, spec))
        throw Error(what + ": cannot write " + path + ": " +
                    (out ? out->geterror() : OIIO::geterror()));
    if (!out->write_image(OIIO::TypeDesc::UINT8, rgba) || !out->close())
        throw Error(what + ": cannot write " + path + ": " + out->geterror());
}

PngHeader readPngHeader(const std::string& path, const std::string& what) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw InputError(what + ": " + path + " is missing");
    unsigned char b[29] = {};
    f.read(reinterpret_cast<char*>(b), sizeof b);
    static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (f.gcount() != sizeof b ||
        std::char_traits<char>::compare(reinterpret_cast<const char*>(b),
                                        reinterpret_cast<const char*>(kSignature), 8) != 0 ||
        std::char_traits<char>::compare(reinterpret_cast<const char*>(b + 12), "IHDR", 4) != 0)
        throw InputError(what + ": " + path + " is not a PNG file");
    auto be32 = [&](int o) {
        return int((uint32_t(b[o]) << 24) | (uint32_t(b[o + 1]) << 16) | (uint32_t(b[o + 2]) << 8) |
                   uint32_t(b[o + 3]));
    };
    PngHeader h;
    h.width = be32(16);
    h.height = be32(20);
    h.bitDepth = b[24];
    h.colorType = b[25];
    return h;
}

void readRgbaPng(const std::string& path, int width, int height, uint8_t* rgba,
                 const std::string& what) {
    const PngHeader h = readPngHeader(path, what);
    if (h.width != width || h.height != height)
        throw InputError(what + ": " + path + " is " + std::to_string(h.width) + " x " +
                         std::to_string(h.height) + " pixels, expected " + std::to_string(width) +
                         " x " + std::to_string(height));
    if (h.bitDepth != 8 || h.colorType != 6)
        throw InputError(what + ": " + path + " is not an 8-bit RGBA PNG (bit depth " +
                         std::to_string(h.bitDepth) + ", colour type " +
                         std::to_string(h.colorType) +
                         "); material slices are 32-bit RGBA, never palette or RGB");
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = OIIO::ImageInput::open(path, &config);
    if (!in) throw InputError(what + ": cannot read " + path + ": " + OIIO::geterror());
    const bool ok = in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, rgba);
    const std::string error = ok ? std::string() : in->geterror();
    in->close();
    if (!ok) throw InputError(what + ": cannot read " + path + ": " + error);
}

} // namespace detail
} // namespace metamer
