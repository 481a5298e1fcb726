// Shared fixtures of the export tests: a J750-like material table, random material volumes
// with uniform regions (tiles) and noise, temporary folders, and an independent zip/PNG reader.
#pragma once

#include <metamer/export/MaterialStack.h>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <zip.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace metamer {
namespace test {

namespace efs = std::filesystem;

/// C, M, Y, K, W, T with a translucent clear (alpha < 255 must survive the PNG round trip).
inline std::vector<MaterialInfo> j750Materials() {
    return {{"VeroCyan-V", {0, 160, 230, 255}},      {"VeroMagenta-V", {230, 0, 126, 255}},
            {"VeroYellow-V", {255, 230, 0, 255}},    {"VeroBlack", {20, 20, 20, 255}},
            {"VeroPureWhite", {250, 250, 250, 255}}, {"VeroClear", {220, 235, 240, 40}}};
}

/// A material volume held densely in memory: x fastest, then y, then z.
struct DenseMaterials {
    MaterialVolumeInfo info;
    std::vector<uint8_t> voxels;
    const uint8_t* slice(int32_t z) const {
        return voxels.data() + size_t(z) * size_t(info.dims.x) * size_t(info.dims.y);
    }
    uint8_t at(int32_t x, int32_t y, int32_t z) const {
        return voxels[(size_t(z) * size_t(info.dims.y) + size_t(y)) * size_t(info.dims.x) +
                      size_t(x)];
    }
};

/// Random volume: a uniform white core (8-aligned, to become tiles), a band of empty voxels,
/// and random materials 0..maxMaterial elsewhere.
inline DenseMaterials randomMaterials(glm::ivec3 dims, glm::dvec3 voxel, uint32_t seed,
                                      int maxMaterial = 6) {
    DenseMaterials d;
    d.info.dims = dims;
    d.info.voxelSize = voxel;
    d.info.originMm = {1.5, -2.25, 0.125};
    d.info.materials = j750Materials();
    d.info.metadata = {{"near_depth_mm", 0.5}, {"seed", seed}};
    d.voxels.resize(size_t(dims.x) * size_t(dims.y) * size_t(dims.z));
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int> pick(0, maxMaterial);
    for (int32_t z = 0; z < dims.z; ++z)
        for (int32_t y = 0; y < dims.y; ++y)
            for (int32_t x = 0; x < dims.x; ++x) {
                uint8_t m;
                if (x >= 8 && x < 24 && y >= 8 && y < 24 && z < 16)
                    m = 5; // white core
                else if (x < 3)
                    m = 0; // empty band
                else
                    m = uint8_t(pick(rng));
                d.voxels[(size_t(z) * size_t(dims.y) + size_t(y)) * size_t(dims.x) + size_t(x)] = m;
            }
    return d;
}

/// A fresh folder, removed at the end of the test.
class TempDir {
public:
    TempDir() {
        std::string t = (efs::temp_directory_path() / "metamer-export-XXXXXX").string();
        if (!::mkdtemp(t.data())) throw std::runtime_error("mkdtemp");
        mPath = t;
    }
    ~TempDir() {
        std::error_code ec;
        efs::remove_all(mPath, ec);
    }
    efs::path operator/(const std::string& name) const { return mPath / name; }
    const efs::path& path() const { return mPath; }
    /// Everything inside, relative names (hidden files too).
    std::vector<std::string> list() const {
        std::vector<std::string> names;
        for (const auto& e : efs::directory_iterator(mPath))
            names.push_back(e.path().filename().string());
        std::sort(names.begin(), names.end());
        return names;
    }

private:
    efs::path mPath;
};

inline std::string fileBytes(const efs::path& p) {
    std::ifstream f(p, std::ios::binary);
    std::ostringstream s;
    s << f.rdbuf();
    return s.str();
}

/// All files of a folder, name → bytes (for byte-identical comparisons).
inline std::map<std::string, std::string> folderBytes(const efs::path& dir) {
    std::map<std::string, std::string> out;
    for (const auto& e : efs::directory_iterator(dir))
        out[e.path().filename().string()] = fileBytes(e.path());
    return out;
}

/// A zip archive's entries in archive order, read with libzip (independent of the writer's
/// staging files): name, compression method, bytes.
struct ZipEntry {
    std::string name;
    int32_t method = -1;
    std::string bytes;
};
inline std::vector<ZipEntry> readZip(const efs::path& path) {
    int error = 0;
    zip_t* za = zip_open(path.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &error);
    if (!za) throw std::runtime_error("cannot open zip " + path.string());
    std::vector<ZipEntry> out;
    const zip_int64_t n = zip_get_num_entries(za, 0);
    for (zip_int64_t i = 0; i < n; ++i) {
        zip_stat_t st;
        zip_stat_index(za, zip_uint64_t(i), 0, &st);
        ZipEntry e;
        e.name = st.name;
        e.method = st.comp_method;
        e.bytes.resize(size_t(st.size));
        zip_file_t* f = zip_fopen_index(za, zip_uint64_t(i), 0);
        if (!f || zip_fread(f, e.bytes.data(), st.size) != zip_int64_t(st.size))
            throw std::runtime_error("cannot read zip entry " + e.name);
        zip_fclose(f);
        out.push_back(std::move(e));
    }
    zip_close(za);
    return out;
}

/// An RGBA image read with OIIO (unassociated alpha), with its spec.
struct RgbaImage {
    int width = 0, height = 0, channels = 0;
    OIIO::TypeDesc format;
    std::vector<uint8_t> pixels; // 4 bytes per pixel
    std::array<uint8_t, 4> at(int c, int r) const {
        const size_t o = (size_t(r) * size_t(width) + size_t(c)) * 4;
        return {pixels[o], pixels[o + 1], pixels[o + 2], pixels[o + 3]};
    }
};
inline RgbaImage readImage(const efs::path& path) {
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = OIIO::ImageInput::open(path.string(), &config);
    if (!in) throw std::runtime_error("OIIO cannot open " + path.string());
    RgbaImage img;
    img.width = in->spec().width;
    img.height = in->spec().height;
    img.channels = in->spec().nchannels;
    img.format = in->spec().format;
    img.pixels.resize(size_t(img.width) * size_t(img.height) * 4);
    in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, img.pixels.data());
    in->close();
    return img;
}

/// PNG colour type and bit depth straight from the IHDR bytes.
inline std::pair<int, int> pngBitDepthAndColorType(const std::string& bytes) {
    if (bytes.size() < 26 || bytes.compare(12, 4, "IHDR") != 0) return {-1, -1};
    return {uint8_t(bytes[24]), uint8_t(bytes[25])};
}

} // namespace test
} // namespace metamer
