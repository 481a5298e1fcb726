// Synthetic dense volumes for the halftoner's tests and a driver that feeds them slice by
// slice exactly as the tools do (from the band start, with the next slice).
#pragma once

#include <metamer/halftone/LayeredHalftoner.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

namespace metamer {
namespace test {

struct DenseVolume {
    glm::ivec3 dims{0};
    glm::dvec3 voxel{0.0423, 0.0847, 0.027};
    std::vector<int32_t> object; // [z][y][x]
    std::vector<float> distance;
    std::array<std::vector<float>, 5> tone; // planar C, M, Y, K, γ per voxel

    size_t sliceSize() const { return size_t(dims.x) * size_t(dims.y); }
    size_t at(int x, int y, int z) const {
        return (size_t(z) * size_t(dims.y) + size_t(y)) * size_t(dims.x) + size_t(x);
    }
    HalftoneSlice slice(int32_t z) const {
        HalftoneSlice s;
        s.z = z;
        const size_t o = size_t(z) * sliceSize();
        s.object = object.data() + o;
        s.distance = distance.data() + o;
        for (int c = 0; c < 5; ++c)
            s.tonePlanes[size_t(c)] = tone[size_t(c)].data() + o;
        return s;
    }
};

/// A slab filling the whole x-y extent between slices z0 and z1 - 1 (its top and bottom faces
/// are the surface; the box's sides are not), with one constant tone.
inline DenseVolume flatSlab(glm::ivec3 dims, int z0, int z1, const std::array<float, 5>& tone) {
    DenseVolume v;
    v.dims = dims;
    const size_t n = size_t(dims.x) * size_t(dims.y) * size_t(dims.z);
    v.object.assign(n, 0);
    v.distance.assign(n, 0.0f);
    for (auto& t : v.tone)
        t.assign(n, 0.0f);
    for (int z = z0; z < z1; ++z)
        for (int y = 0; y < dims.y; ++y)
            for (int x = 0; x < dims.x; ++x) {
                const size_t i = v.at(x, y, z);
                v.object[i] = 1;
                v.distance[i] = float(std::min(z - z0, z1 - 1 - z) * v.voxel.z);
                for (int c = 0; c < 5; ++c)
                    v.tone[size_t(c)][i] = tone[size_t(c)];
            }
    return v;
}

/// Halftones slices [zBegin, zEnd) of v, feeding from the band start; returns their materials.
inline std::vector<uint8_t> halftoneRange(const DenseVolume& v, const HalftoneOptions& options,
                                          const Printer& printer, int32_t zBegin, int32_t zEnd) {
    LayeredHalftoner ht(options, printer, v.dims, v.voxel);
    std::vector<uint8_t> out(size_t(zEnd - zBegin) * v.sliceSize());
    std::vector<uint8_t> scratch(v.sliceSize());
    for (int32_t z = ht.bandStart(zBegin); z < zEnd; ++z) {
        const HalftoneSlice cur = v.slice(z);
        const HalftoneSlice next = z + 1 < v.dims.z ? v.slice(z + 1) : HalftoneSlice{};
        uint8_t* dst =
            z >= zBegin ? out.data() + size_t(z - zBegin) * v.sliceSize() : scratch.data();
        ht.process(cur, z + 1 < v.dims.z ? &next : nullptr, dst);
    }
    return out;
}

} // namespace test
} // namespace metamer
