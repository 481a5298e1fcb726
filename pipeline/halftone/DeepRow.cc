// The halftoner's deep-voxel pass (DeepRow.h): eight voxels per step in AVX-512 (64-bit
// multiply, masks, gather), four in AVX2 (the multiply from 32-bit products), the scalar twin
// for the tails and other CPUs. Same bytes from all three (tests/halftone/TestDeepRow.cc).
#include "DeepRow.h"

#include <metamer/core/Hash.h>
#include <metamer/slab/SliceStream.h>

// GCC 12's AVX-512 shift intrinsics start from an undefined register (_mm512_undefined), which
// its own -Wmaybe-uninitialized reports inside the header.
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>

#include <cstring>

namespace metamer {
namespace detail {

bool cpuHasAvx512() {
    static const bool yes =
        __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
        __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw");
    return yes;
}

bool cpuHasAvx2() {
    static const bool yes = __builtin_cpu_supports("avx2");
    return yes;
}

void deepRowScalar(const DeepRow& r) {
    for (int32_t k = 0; k < r.n; ++k) {
        const float d = r.distance[k];
        const uint32_t p = r.payload[k];
        const bool solid = r.object[k] != 0;
        const bool deep = solid && r.layer[k] == kNotNear && d - d == 0.0f && p != kNoPayload;
        uint8_t mat = solid ? r.white : 0;
        if (deep) {
            const uint64_t t = r.threshold ? r.threshold : r.payloadThreshold[p];
            if ((mix64(r.plane[k] ^ r.z) >> 11) < t) mat = r.clear;
        }
        r.out[k] = mat;
    }
}

namespace {

/// Voxels k … n − 1 of the row, one at a time.
void scalarFrom(const DeepRow& r, int32_t k) {
    DeepRow tail = r;
    tail.layer += k;
    tail.object += k;
    tail.distance += k;
    tail.payload += k;
    tail.plane += k;
    tail.out += k;
    tail.n = r.n - k;
    deepRowScalar(tail);
}

/// a · c mod 2^64 per 64-bit lane from 32-bit products (AVX2 has no 64-bit multiply); cHi =
/// c >> 32.
__attribute__((target("avx2"), always_inline)) inline __m256i mulLo64(__m256i a, __m256i c,
                                                                      __m256i cHi) {
    const __m256i lo = _mm256_mul_epu32(a, c);
    const __m256i cross =
        _mm256_add_epi64(_mm256_mul_epu32(_mm256_srli_epi64(a, 32), c), _mm256_mul_epu32(a, cHi));
    return _mm256_add_epi64(lo, _mm256_slli_epi64(cross, 32));
}

} // namespace

__attribute__((target("avx2"))) bool deepRowAvx2(const DeepRow& r) {
    if (!cpuHasAvx2()) return false;
    const __m256i c0 = _mm256_set1_epi64x(int64_t(0x9e3779b97f4a7c15ull));
    const __m256i c1 = _mm256_set1_epi64x(int64_t(0xbf58476d1ce4e5b9ull));
    const __m256i c1hi = _mm256_srli_epi64(c1, 32);
    const __m256i c2 = _mm256_set1_epi64x(int64_t(0x94d049bb133111ebull));
    const __m256i c2hi = _mm256_srli_epi64(c2, 32);
    const __m256i zv = _mm256_set1_epi64x(int64_t(r.z));
    const __m256i uniform = _mm256_set1_epi64x(int64_t(r.threshold));
    const __m128i notNear = _mm_set1_epi32(kNotNear), none = _mm_set1_epi32(-1);
    const __m128i zero = _mm_setzero_si128();
    const __m128i whiteV = _mm_set1_epi32(r.white), clearV = _mm_set1_epi32(r.clear);
    const __m128i packBytes =
        _mm_setr_epi8(0, 4, 8, 12, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1);
    const __m256i lowHalves = _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6);
    int32_t k = 0;
    for (; k + 4 <= r.n; k += 4) {
        const __m128i obj = _mm_loadu_si128(reinterpret_cast<const __m128i*>(r.object + k));
        const __m128 d = _mm_loadu_ps(r.distance + k);
        const __m128i p = _mm_loadu_si128(reinterpret_cast<const __m128i*>(r.payload + k));
        int32_t l4;
        std::memcpy(&l4, r.layer + k, 4);
        const __m128i lay = _mm_cvtepu8_epi32(_mm_cvtsi32_si128(l4));
        const __m128i empty = _mm_cmpeq_epi32(obj, zero);
        const __m128i finite = _mm_castps_si128(_mm_cmpeq_ps(_mm_sub_ps(d, d), _mm_setzero_ps()));
        const __m128i deep = _mm_andnot_si128(
            empty, _mm_and_si128(_mm_and_si128(_mm_cmpeq_epi32(lay, notNear), finite),
                                 _mm_andnot_si128(_mm_cmpeq_epi32(p, none), _mm_set1_epi32(-1))));
        __m128i mat = _mm_andnot_si128(empty, whiteV);
        if (_mm_movemask_epi8(deep)) {
            const __m256i deep64 = _mm256_cvtepi32_epi64(deep);
            const __m256i t =
                r.threshold
                    ? uniform
                    : _mm256_mask_i32gather_epi64(
                          _mm256_setzero_si256(),
                          reinterpret_cast<const long long*>(r.payloadThreshold), p, deep64, 8);
            __m256i v = _mm256_xor_si256(
                _mm256_loadu_si256(reinterpret_cast<const __m256i*>(r.plane + k)), zv);
            v = _mm256_add_epi64(v, c0);
            v = mulLo64(_mm256_xor_si256(v, _mm256_srli_epi64(v, 30)), c1, c1hi);
            v = mulLo64(_mm256_xor_si256(v, _mm256_srli_epi64(v, 27)), c2, c2hi);
            v = _mm256_srli_epi64(_mm256_xor_si256(v, _mm256_srli_epi64(v, 31)), 11);
            // Both below 2^63, so the signed compare is exact.
            const __m256i below = _mm256_and_si256(_mm256_cmpgt_epi64(t, v), deep64);
            const __m128i below32 =
                _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(below, lowHalves));
            mat = _mm_blendv_epi8(mat, clearV, below32);
        }
        const int32_t bytes = _mm_cvtsi128_si32(_mm_shuffle_epi8(mat, packBytes));
        std::memcpy(r.out + k, &bytes, 4);
    }
    scalarFrom(r, k);
    return true;
}

__attribute__((target("avx512f,avx512dq,avx512vl,avx512bw"))) bool deepRowAvx512(const DeepRow& r) {
    if (!cpuHasAvx512()) return false;
    const __m512i c0 = _mm512_set1_epi64(int64_t(0x9e3779b97f4a7c15ull));
    const __m512i c1 = _mm512_set1_epi64(int64_t(0xbf58476d1ce4e5b9ull));
    const __m512i c2 = _mm512_set1_epi64(int64_t(0x94d049bb133111ebull));
    const __m512i zv = _mm512_set1_epi64(int64_t(r.z));
    const __m512i uniform = _mm512_set1_epi64(int64_t(r.threshold));
    const __m256i notNear = _mm256_set1_epi32(kNotNear), none = _mm256_set1_epi32(-1);
    const __m256i zero = _mm256_setzero_si256();
    const __m256i whiteV = _mm256_set1_epi32(r.white), clearV = _mm256_set1_epi32(r.clear);
    int32_t k = 0;
    for (; k + 8 <= r.n; k += 8) {
        const __m256i obj = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(r.object + k));
        const __m256 d = _mm256_loadu_ps(r.distance + k);
        const __m256i p = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(r.payload + k));
        const __m256i lay =
            _mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(r.layer + k)));
        const __mmask8 solid = _mm256_cmpneq_epi32_mask(obj, zero);
        const __mmask8 deep =
            solid & _mm256_cmpeq_epi32_mask(lay, notNear) &
            _mm256_cmp_ps_mask(_mm256_sub_ps(d, d), _mm256_setzero_ps(), _CMP_EQ_OQ) &
            _mm256_cmpneq_epi32_mask(p, none);
        __m256i mat = _mm256_maskz_mov_epi32(solid, whiteV);
        if (deep) {
            const __m512i t = r.threshold
                                  ? uniform
                                  : _mm512_mask_i32gather_epi64(_mm512_setzero_si512(), deep, p,
                                                                r.payloadThreshold, 8);
            __m512i v = _mm512_xor_si512(_mm512_loadu_si512(r.plane + k), zv);
            v = _mm512_add_epi64(v, c0);
            v = _mm512_mullo_epi64(_mm512_xor_si512(v, _mm512_srli_epi64(v, 30)), c1);
            v = _mm512_mullo_epi64(_mm512_xor_si512(v, _mm512_srli_epi64(v, 27)), c2);
            v = _mm512_srli_epi64(_mm512_xor_si512(v, _mm512_srli_epi64(v, 31)), 11);
            const __mmask8 below = _mm512_mask_cmplt_epu64_mask(deep, v, t);
            mat = _mm256_mask_mov_epi32(mat, below, clearV);
        }
        _mm_storel_epi64(reinterpret_cast<__m128i*>(r.out + k), _mm256_cvtepi32_epi8(mat));
    }
    scalarFrom(r, k);
    return true;
}

} // namespace detail
} // namespace metamer
