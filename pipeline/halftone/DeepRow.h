/// @file DeepRow.h
/// @brief The halftoner's pass over the empty and deep voxels of a row span (detail), in
/// AVX-512 and AVX2 with a scalar twin that gives the same bytes; chosen at run time.
///
/// For k < n: out[k] = 0 if object[k] = 0; else, if the voxel is deep (layer[k] = kNotNear, a
/// finite distance, a payload), clear where mix64(plane[k] ^ z) >> 11 is below its threshold
/// (`threshold` if nonzero — every payload has it, no table read — else
/// payloadThreshold[payload[k]]), and white otherwise, near voxels too (the layers overwrite
/// them later). plane[k] = mix64(mix64(mix64(seed) ^ x) ^ y) of the row's voxels, so the hash
/// is hashVoxel(x, y, z, seed) (core/Hash.h).
#pragma once

#include <cstdint>

namespace metamer {
namespace detail {

inline constexpr uint8_t kNotNear = 0xff; // layer map value of empty and deep voxels

struct DeepRow {
    const uint8_t* layer = nullptr;
    const int32_t* object = nullptr;
    const float* distance = nullptr;
    const uint32_t* payload = nullptr;
    const uint64_t* plane = nullptr;
    const uint64_t* payloadThreshold = nullptr; ///< indices < 2^31 for the vector versions
    uint64_t threshold = 0;
    int32_t n = 0;
    uint32_t z = 0;
    uint8_t white = 0, clear = 0;
    uint8_t* out = nullptr;
};

void deepRowScalar(const DeepRow& row);
/// Return false (and do nothing) where the CPU lacks the instructions.
bool deepRowAvx2(const DeepRow& row);
bool deepRowAvx512(const DeepRow& row);

/// The widest vector version the CPU has; false (nothing done) where it has neither.
inline bool deepRowVector(const DeepRow& row) {
    return deepRowAvx512(row) || deepRowAvx2(row);
}

/// AVX-512 F, DQ (vpmullq), VL and BW; AVX2.
bool cpuHasAvx512();
bool cpuHasAvx2();

} // namespace detail
} // namespace metamer
