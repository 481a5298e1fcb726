/// @file Hash.h
/// @brief Counter-based randomness: a value depends only on (x, y, z, seed), so results are the
/// same for any thread count, chunking or shard split (docs/design.md §"Determinism").
#pragma once

#include <cstdint>

namespace metamer {

/// SplitMix64 finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mix.
inline uint64_t mix64(uint64_t v) {
    v += 0x9e3779b97f4a7c15ull;
    v = (v ^ (v >> 30)) * 0xbf58476d1ce4e5b9ull;
    v = (v ^ (v >> 27)) * 0x94d049bb133111ebull;
    return v ^ (v >> 31);
}

/// A 64-bit hash of a voxel index and a seed.
inline uint64_t hashVoxel(int32_t x, int32_t y, int32_t z, uint64_t seed) {
    uint64_t h = mix64(seed);
    h = mix64(h ^ uint32_t(x));
    h = mix64(h ^ uint32_t(y));
    return mix64(h ^ uint32_t(z));
}

/// A uniform number in [0, 1) from a voxel index and a seed (53 bits).
inline double uniformAtVoxel(int32_t x, int32_t y, int32_t z, uint64_t seed) {
    return double(hashVoxel(x, y, z, seed) >> 11) * (1.0 / 9007199254740992.0);
}

} // namespace metamer
