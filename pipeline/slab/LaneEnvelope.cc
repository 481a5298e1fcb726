// The lane transform of LaneEnvelope.h: a scalar twin, an AVX-512F version and an AVX2 one that
// perform the same IEEE operations in the same order, lane by lane, so that their results are
// the same bits (tests/slab/TestLaneEnvelope.cc checks it). All are compiled without
// floating-point contraction: a fused multiply-add in one and not another would change the last
// bit (the function attributes keep it off even under -mfma or -march=native).
#include "LaneEnvelope.h"

#include <algorithm>
#include <cmath>

#if defined(__x86_64__) && defined(__GNUC__)
// GCC 12's AVX-512 conversion intrinsics start from an undefined register (_mm512_undefined),
// which its own -Wuninitialized reports inside the header.
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>
// x86-64: the AVX-512F and AVX2 versions, each compiled for its instruction set by a function
// attribute (not the command line) and chosen at run time.
#define METAMER_LANES_X86 1
#endif

namespace metamer {
namespace detail {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

} // namespace

__attribute__((optimize("fp-contract=off"))) void laneTransformScalar(const LaneProblem& q,
                                                                      LaneScratch& s) {
    if (q.hi < q.lo) return;
    s.reserve(size_t(q.hi - q.lo + 1));
    const double sp = q.spacing, inv = 1.0 / (2.0 * q.spacing), lo = double(q.lo);
    for (int lane = 0; lane < kLanes; ++lane) {
        // Slot of position p (a double holding an integer) in the position-major buffers.
        auto slot = [&](double p) { return size_t((p - lo) * kLanes + double(lane)); };
        double top = -1, prv = -1, topP = 0, topH = 0, prvP = 0, prvH = 0;
        for (int32_t i = q.lo; i <= q.hi; ++i) {
            const size_t in = size_t(i) * q.stride + size_t(lane);
            const double fv = q.f[in];
            if (!(fv < kInf)) continue;
            const double pos = double(i) * sp;
            const double hv = fv + pos * pos;
            while (prv >= 0 && (hv - topH) * (topP - prvP) <= (topH - prvH) * (pos - topP)) {
                const size_t r = slot(prv); // the new top's record: its predecessor
                top = prv;
                topP = prvP;
                topH = prvH;
                prv = s.link[r];
                prvH = s.h[r];
                prvP = prv * sp;
            }
            const size_t r = slot(double(i));
            s.link[r] = top;
            s.h[r] = topH;
            s.f[r] = fv;
            s.feature[r] = double(q.feature[in]);
            s.start[r] = top >= 0 ? (hv - topH) / (pos - topP) * inv : -kInf;
            prv = top;
            prvP = topP;
            prvH = topH;
            top = double(i);
            topP = pos;
            topH = hv;
        }
        if (top < 0) { // no site in this lane
            for (int32_t x = q.lo; x <= q.hi; ++x) {
                q.outValue[size_t(x) * q.outStride + size_t(lane)] = kInf;
                q.outFeature[size_t(x) * q.outStride + size_t(lane)] = kNoFeature;
            }
            continue;
        }
        // Downwards: x belongs to the top-most segment that starts before it.
        double cur = top;
        size_t r = slot(cur);
        double curP = cur * sp, curF = s.f[r], curFeat = s.feature[r], curT = s.start[r];
        for (int32_t x = q.hi; x >= q.lo; --x) {
            const double xd = double(x);
            while (xd <= curT) {
                cur = s.link[r];
                r = slot(cur);
                curP = cur * sp;
                curF = s.f[r];
                curFeat = s.feature[r];
                curT = s.start[r];
            }
            const double d = xd * sp - curP;
            q.outValue[size_t(x) * q.outStride + size_t(lane)] = d * d + curF;
            q.outFeature[size_t(x) * q.outStride + size_t(lane)] = uint32_t(curFeat);
        }
    }
}

void rowsToLanesScalar(const RowsToLanes& j) {
    for (int r = 0; r < kLanes; ++r) {
        double* lane = j.laneValues + size_t(r);
        uint32_t* laneFeature = j.laneFeatures + size_t(r);
        if (r >= j.count) { // past the rows given: a lane without sites
            for (int32_t x = j.x0; x <= j.x1; ++x) {
                lane[size_t(x) * kLanes] = kInf;
                laneFeature[size_t(x) * kLanes] = kNoFeature;
            }
            continue;
        }
        const double* src = j.values + size_t(r) * j.stride;
        const uint32_t* srcFeature = j.features + size_t(r) * j.stride;
        for (int32_t x = j.x0; x <= j.x1; ++x) {
            lane[size_t(x) * kLanes] = src[x];
            laneFeature[size_t(x) * kLanes] = srcFeature[x];
        }
    }
}

void lanesToRowsScalar(const LanesToRows& j) {
    // Selects rather than a branch (ownership alternates along the row's other objects),
    // through local restrict pointers so the loop keeps them in registers.
    for (int r = 0; r < j.count; ++r) {
        const size_t row = size_t(r) * j.stride;
        const int32_t* __restrict owner = j.owner + row;
        float* __restrict d = j.distance + row;
        uint32_t* __restrict f = j.payload + row;
        const double* __restrict v = j.laneValues + size_t(r);
        const uint32_t* __restrict vf = j.laneFeatures + size_t(r);
        for (int32_t x = j.from[r]; x <= j.to[r]; ++x) {
            const size_t k = size_t(x) * kLanes;
            const bool mine = owner[x] == j.id;
            const float value = std::sqrt(float(v[k]));
            d[x] = mine ? value : d[x];
            f[x] = mine ? vf[k] : f[x];
        }
    }
}

#ifdef METAMER_LANES_X86

namespace {

#define METAMER_AVX512 __attribute__((target("avx512f"), optimize("fp-contract=off")))

/// A segment of the eight lanes' envelopes, in registers: its slot in the position-major
/// buffers (−1: none), position p (mm), h = f + p² and start t.
struct Segment {
    __m512d slot, p, h, start;
};

/// Moves b into a for the lanes in k.
METAMER_AVX512 inline void take(Segment& a, __mmask8 k, const Segment& b) {
    a.slot = _mm512_mask_mov_pd(a.slot, k, b.slot);
    a.p = _mm512_mask_mov_pd(a.p, k, b.p);
    a.h = _mm512_mask_mov_pd(a.h, k, b.h);
    a.start = _mm512_mask_mov_pd(a.start, k, b.start);
}

/// Position p (mm) of the segments in slots: slot = (i − lo)·8 + lane, so i = ⌊slot/8⌋ + lo
/// (exact in doubles) and p = i·spacing as at the push.
METAMER_AVX512 inline __m512d positionOf(__m512d slot, __m512d lo, __m512d sp) {
    const __m512d i =
        _mm512_add_pd(_mm512_roundscale_pd(_mm512_mul_pd(slot, _mm512_set1_pd(1.0 / kLanes)),
                                           _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC),
                      lo);
    return _mm512_mul_pd(i, sp);
}

/// The predecessor of the segments at `of` (slots), for the lanes in k (others keep a): its
/// slot, h and start from the record at `of`; h only where `withH` (the build needs it).
METAMER_AVX512 inline void gatherPredecessor(Segment& a, __mmask8 k, __m512d of,
                                             const LaneScratch& s, __m512d lo, __m512d sp,
                                             bool withH) {
    const __m256i at = _mm512_cvttpd_epi32(of);
    a.slot = _mm512_mask_i32gather_pd(a.slot, k, at, s.link.data(), 8);
    a.start = _mm512_mask_i32gather_pd(a.start, k, at, s.start.data(), 8);
    if (withH) a.h = _mm512_mask_i32gather_pd(a.h, k, at, s.h.data(), 8);
    const __mmask8 real = _mm512_mask_cmp_pd_mask(k, a.slot, _mm512_setzero_pd(), _CMP_GE_OQ);
    a.p = _mm512_mask_mov_pd(a.p, real, positionOf(a.slot, lo, sp));
}

// The record of a segment (at its slot) holds its predecessor's slot, h and start, and its
// own f and feature; the top three segments of every lane (top, a = its predecessor, b =
// a's) stay in registers. A pop moves them down and gathers the new third one, which only a
// second pop at the same position waits for; a step down in the fill takes the predecessor
// from registers and gathers the next one. Positions come from slots by arithmetic, not
// from memory. The operations on values are those of the scalar twin.
METAMER_AVX512 void transformAvx512(const LaneProblem& q, LaneScratch& s) {
    const __m512d zero = _mm512_setzero_pd(), minus1 = _mm512_set1_pd(-1.0);
    const __m512d inf = _mm512_set1_pd(kInf), sp = _mm512_set1_pd(q.spacing);
    const __m512d inv = _mm512_set1_pd(1.0 / (2.0 * q.spacing));
    const __m512d lo = _mm512_set1_pd(double(q.lo));
    const __m512d lanes = _mm512_set_pd(7, 6, 5, 4, 3, 2, 1, 0);
    const Segment none{minus1, zero, zero, _mm512_set1_pd(-kInf)};

    Segment top = none, a = none, b = none;
    for (int32_t i = q.lo; i <= q.hi; ++i) {
        const size_t in = size_t(i) * q.stride;
        const __m512d fv = _mm512_loadu_pd(q.f + in);
        const __mmask8 push = _mm512_cmp_pd_mask(fv, inf, _CMP_LT_OQ);
        if (!push) continue;
        const double posS = double(i) * q.spacing;
        const __m512d pos = _mm512_set1_pd(posS);
        const __m512d hv = _mm512_add_pd(fv, _mm512_set1_pd(posS * posS));
        for (;;) {
            const __mmask8 has = _mm512_mask_cmp_pd_mask(push, a.slot, zero, _CMP_GE_OQ);
            const __m512d lhs = _mm512_mul_pd(_mm512_sub_pd(hv, top.h), _mm512_sub_pd(top.p, a.p));
            const __m512d rhs = _mm512_mul_pd(_mm512_sub_pd(top.h, a.h), _mm512_sub_pd(pos, top.p));
            const __mmask8 pop = _mm512_mask_cmp_pd_mask(has, lhs, rhs, _CMP_LE_OQ);
            if (!pop) break;
            take(top, pop, a);
            take(a, pop, b);
            b.slot = _mm512_mask_mov_pd(b.slot, pop, minus1);
            gatherPredecessor(b, _mm512_mask_cmp_pd_mask(pop, a.slot, zero, _CMP_GE_OQ), a.slot, s,
                              lo, sp, /*withH=*/true);
        }
        // The new segment's start and its record at row i; lanes that do not push leave
        // theirs unlinked.
        const __mmask8 after = _mm512_cmp_pd_mask(top.slot, zero, _CMP_GE_OQ);
        const __m512d start = _mm512_mask_mul_pd(
            _mm512_set1_pd(-kInf), after,
            _mm512_div_pd(_mm512_sub_pd(hv, top.h), _mm512_sub_pd(pos, top.p)), inv);
        const size_t r = size_t(i - q.lo) * kLanes;
        _mm512_storeu_pd(s.link.data() + r, top.slot);
        _mm512_storeu_pd(s.h.data() + r, top.h);
        _mm512_storeu_pd(s.start.data() + r, top.start);
        _mm512_storeu_pd(s.f.data() + r, fv);
        _mm512_storeu_pd(s.feature.data() + r,
                         _mm512_cvtepu32_pd(
                             _mm256_loadu_si256(reinterpret_cast<const __m256i*>(q.feature + in))));
        const Segment fresh{_mm512_add_pd(_mm512_set1_pd(double(r)), lanes), pos, hv, start};
        take(b, push, a);
        take(a, push, top);
        take(top, push, fresh);
    }

    // Downwards: the current segment and its predecessor in registers. Lanes without a site
    // keep start −∞ (they never step down) and give +∞ and kNoFeature.
    const __mmask8 any = _mm512_cmp_pd_mask(top.slot, zero, _CMP_GE_OQ);
    Segment cur = top, prv = a;
    __m256i at = _mm512_cvttpd_epi32(cur.slot);
    __m512d curF = _mm512_mask_i32gather_pd(inf, any, at, s.f.data(), 8);
    __m512d curFeature =
        _mm512_mask_i32gather_pd(_mm512_set1_pd(double(kNoFeature)), any, at, s.feature.data(), 8);
    for (int32_t x = q.hi; x >= q.lo; --x) {
        const __m512d xd = _mm512_set1_pd(double(x));
        __mmask8 moved = 0;
        for (;;) {
            const __mmask8 down = _mm512_cmp_pd_mask(xd, cur.start, _CMP_LE_OQ);
            if (!down) break;
            moved |= down;
            take(cur, down, prv);
            gatherPredecessor(prv, down, cur.slot, s, lo, sp, /*withH=*/false);
        }
        if (moved) {
            at = _mm512_cvttpd_epi32(cur.slot);
            curF = _mm512_mask_i32gather_pd(curF, moved, at, s.f.data(), 8);
            curFeature = _mm512_mask_i32gather_pd(curFeature, moved, at, s.feature.data(), 8);
        }
        const __m512d d = _mm512_sub_pd(_mm512_mul_pd(xd, sp), cur.p);
        const __m512d v = _mm512_mask_add_pd(inf, any, _mm512_mul_pd(d, d), curF);
        _mm512_storeu_pd(q.outValue + size_t(x) * q.outStride, v);
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(q.outFeature + size_t(x) * q.outStride),
                            _mm512_cvttpd_epu32(curFeature));
    }
}

#define METAMER_AVX512VL __attribute__((target("avx2,avx512f,avx512vl")))

/// Transposes the 8 × 8 doubles in r[0..7] (row i, element j → row j, element i).
METAMER_AVX512VL inline void transpose8(__m512d r[8]) {
    __m512d a[8], b[8];
    for (int i = 0; i < 8; i += 2) {
        a[i] = _mm512_unpacklo_pd(r[i], r[i + 1]);     // r_i[0] r_i+1[0] r_i[2] r_i+1[2] …
        a[i + 1] = _mm512_unpackhi_pd(r[i], r[i + 1]); // r_i[1] r_i+1[1] r_i[3] r_i+1[3] …
    }
    const __m512i lo2 = _mm512_set_epi64(13, 12, 5, 4, 9, 8, 1, 0);
    const __m512i hi2 = _mm512_set_epi64(15, 14, 7, 6, 11, 10, 3, 2);
    for (int i = 0; i < 8; i += 4)
        for (int k = 0; k < 2; ++k) {
            b[i + k] = _mm512_permutex2var_pd(a[i + k], lo2, a[i + k + 2]);
            b[i + k + 2] = _mm512_permutex2var_pd(a[i + k], hi2, a[i + k + 2]);
        }
    // b[0] = column 0 of rows 0–3 | column 4 of rows 0–3, b[1]: 1 | 5, b[2]: 2 | 6, b[3]: 3 | 7.
    for (int k = 0; k < 4; ++k) {
        r[k] = _mm512_shuffle_f64x2(b[k], b[k + 4], 0x44);
        r[k + 4] = _mm512_shuffle_f64x2(b[k], b[k + 4], 0xee);
    }
}

/// Transposes the 8 × 8 32-bit values in r[0..7].
METAMER_AVX512VL inline void transpose8(__m256i r[8]) {
    __m256i t[8], u[8];
    for (int i = 0; i < 8; i += 2) {
        t[i] = _mm256_unpacklo_epi32(r[i], r[i + 1]);
        t[i + 1] = _mm256_unpackhi_epi32(r[i], r[i + 1]);
    }
    for (int i = 0; i < 8; i += 4) {
        u[i] = _mm256_unpacklo_epi64(t[i], t[i + 2]);         // column 0 | 4 of rows i..i+3
        u[i + 1] = _mm256_unpackhi_epi64(t[i], t[i + 2]);     // 1 | 5
        u[i + 2] = _mm256_unpacklo_epi64(t[i + 1], t[i + 3]); // 2 | 6
        u[i + 3] = _mm256_unpackhi_epi64(t[i + 1], t[i + 3]); // 3 | 7
    }
    for (int k = 0; k < 4; ++k) {
        r[k] = _mm256_permute2x128_si256(u[k], u[k + 4], 0x20);
        r[k + 4] = _mm256_permute2x128_si256(u[k], u[k + 4], 0x31);
    }
}

METAMER_AVX512VL void rowsToLanesAvx512(const RowsToLanes& j) {
    const __m512d inf = _mm512_set1_pd(kInf);
    const __m256i none = _mm256_set1_epi32(int(kNoFeature));
    for (int32_t x = j.x0 & ~int32_t(kLanes - 1); x <= j.x1; x += kLanes) {
        __m512d v[8];
        __m256i f[8];
        for (int r = 0; r < kLanes; ++r) {
            const size_t at = size_t(r) * j.stride + size_t(x);
            v[r] = r < j.count ? _mm512_loadu_pd(j.values + at) : inf;
            f[r] = r < j.count
                       ? _mm256_loadu_si256(reinterpret_cast<const __m256i*>(j.features + at))
                       : none;
        }
        transpose8(v);
        transpose8(f);
        for (int k = 0; k < kLanes; ++k) {
            const size_t at = size_t(x + k) * kLanes;
            _mm512_storeu_pd(j.laneValues + at, v[k]);
            _mm256_storeu_si256(reinterpret_cast<__m256i*>(j.laneFeatures + at), f[k]);
        }
    }
}

METAMER_AVX512VL void lanesToRowsAvx512(const LanesToRows& j) {
    int32_t first = INT32_MAX, last = INT32_MIN;
    for (int r = 0; r < j.count; ++r)
        if (j.from[r] <= j.to[r]) {
            first = std::min(first, j.from[r]);
            last = std::max(last, j.to[r]);
        }
    if (first > last) return;
    const __m256i id = _mm256_set1_epi32(j.id);
    const __m256i step = _mm256_set_epi32(7, 6, 5, 4, 3, 2, 1, 0);
    for (int32_t x = first & ~int32_t(kLanes - 1); x <= last; x += kLanes) {
        __m512d v[8];
        __m256i f[8];
        for (int k = 0; k < kLanes; ++k) {
            const size_t at = size_t(x + k) * kLanes;
            v[k] = _mm512_loadu_pd(j.laneValues + at);
            f[k] = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(j.laneFeatures + at));
        }
        transpose8(v);
        transpose8(f);
        const __m256i xs = _mm256_add_epi32(_mm256_set1_epi32(x), step);
        for (int r = 0; r < j.count; ++r) {
            // The row's range, then its owner: only voxels inside the range are read.
            const __mmask8 inRange =
                _mm256_cmp_epi32_mask(xs, _mm256_set1_epi32(j.from[r]), _MM_CMPINT_NLT) &
                _mm256_cmp_epi32_mask(xs, _mm256_set1_epi32(j.to[r]), _MM_CMPINT_LE);
            if (!inRange) continue;
            const size_t at = size_t(r) * j.stride + size_t(x);
            const __m256i owner = _mm256_maskz_loadu_epi32(inRange, j.owner + at);
            const __mmask8 mine = _mm256_mask_cmpeq_epi32_mask(inRange, owner, id);
            _mm256_mask_storeu_ps(j.distance + at, mine, _mm256_sqrt_ps(_mm512_cvtpd_ps(v[r])));
            _mm256_mask_storeu_epi32(j.payload + at, mine, f[r]);
        }
    }
}

#undef METAMER_AVX512VL

#undef METAMER_AVX512

#define METAMER_AVX2 __attribute__((target("avx2"), optimize("fp-contract=off")))

// AVX2: four lanes a register, no mask registers, no unsigned conversions. The eight lanes
// run as two independent groups of four (lanes 0–3, then 4–7), each the AVX-512 code above
// operation for operation: a group's pop and step-down loops stop as soon as its own four
// lanes are done. Masks are compare results (all bits of a lane set) that blends read.
// Features are kept in the scratch as doubles offset by −2³¹, so that the signed conversions
// are exact both ways (kNoFeature is 2³¹ − 1 there).

/// One group's segments (as Segment, four lanes).
struct Segment4 {
    __m256d slot, p, h, start;
};

constexpr double kNoFeatureBiased = double(INT32_MAX);

METAMER_AVX2 inline __m128i featureBias() {
    return _mm_set1_epi32(INT32_MIN);
}

/// Moves b into a for the lanes in k.
METAMER_AVX2 inline void take4(Segment4& a, __m256d k, const Segment4& b) {
    a.slot = _mm256_blendv_pd(a.slot, b.slot, k);
    a.p = _mm256_blendv_pd(a.p, b.p, k);
    a.h = _mm256_blendv_pd(a.h, b.h, k);
    a.start = _mm256_blendv_pd(a.start, b.start, k);
}

METAMER_AVX2 inline bool any4(__m256d k) {
    return !_mm256_testz_pd(k, k);
}

/// base[slot] for the lanes in k, src elsewhere. Four loads: on Zen 3 they beat vgatherdpd
/// here. Lanes outside k read slot 0, which exists (the scratch holds at least one position).
METAMER_AVX2 inline __m256d gather4(__m256d src, const double* base, __m256d slot, __m256d k) {
    const __m128i at = _mm256_cvttpd_epi32(_mm256_and_pd(slot, k));
    const __m256d v = _mm256_set_pd(base[_mm_extract_epi32(at, 3)], base[_mm_extract_epi32(at, 2)],
                                    base[_mm_extract_epi32(at, 1)], base[_mm_cvtsi128_si32(at)]);
    return _mm256_blendv_pd(src, v, k);
}

/// As positionOf.
METAMER_AVX2 inline __m256d positionOf4(__m256d slot, __m256d lo, __m256d sp) {
    const __m256d i =
        _mm256_add_pd(_mm256_floor_pd(_mm256_mul_pd(slot, _mm256_set1_pd(1.0 / kLanes))), lo);
    return _mm256_mul_pd(i, sp);
}

/// As gatherPredecessor.
METAMER_AVX2 inline void gatherPredecessor4(Segment4& a, __m256d k, __m256d of,
                                            const LaneScratch& s, __m256d lo, __m256d sp,
                                            bool withH) {
    a.slot = gather4(a.slot, s.link.data(), of, k);
    a.start = gather4(a.start, s.start.data(), of, k);
    if (withH) a.h = gather4(a.h, s.h.data(), of, k);
    const __m256d real = _mm256_and_pd(k, _mm256_cmp_pd(a.slot, _mm256_setzero_pd(), _CMP_GE_OQ));
    a.p = _mm256_blendv_pd(a.p, positionOf4(a.slot, lo, sp), real);
}

/// transformAvx512 for lanes base..base + 3.
METAMER_AVX2 void transformAvx2(const LaneProblem& q, LaneScratch& s, int base) {
    const __m256d zero = _mm256_setzero_pd(), minus1 = _mm256_set1_pd(-1.0);
    const __m256d inf = _mm256_set1_pd(kInf), negInf = _mm256_set1_pd(-kInf);
    const __m256d sp = _mm256_set1_pd(q.spacing), inv = _mm256_set1_pd(1.0 / (2.0 * q.spacing));
    const __m256d lo = _mm256_set1_pd(double(q.lo));
    const __m256d lanes = _mm256_set_pd(base + 3, base + 2, base + 1, base);
    const Segment4 none{minus1, zero, zero, negInf};

    Segment4 top = none, a = none, b = none;
    for (int32_t i = q.lo; i <= q.hi; ++i) {
        const size_t in = size_t(i) * q.stride + size_t(base);
        const __m256d fv = _mm256_loadu_pd(q.f + in);
        const __m256d push = _mm256_cmp_pd(fv, inf, _CMP_LT_OQ);
        if (!any4(push)) continue;
        const double posS = double(i) * q.spacing;
        const __m256d pos = _mm256_set1_pd(posS);
        const __m256d hv = _mm256_add_pd(fv, _mm256_set1_pd(posS * posS));
        for (;;) {
            const __m256d has = _mm256_and_pd(push, _mm256_cmp_pd(a.slot, zero, _CMP_GE_OQ));
            const __m256d lhs = _mm256_mul_pd(_mm256_sub_pd(hv, top.h), _mm256_sub_pd(top.p, a.p));
            const __m256d rhs = _mm256_mul_pd(_mm256_sub_pd(top.h, a.h), _mm256_sub_pd(pos, top.p));
            const __m256d pop = _mm256_and_pd(has, _mm256_cmp_pd(lhs, rhs, _CMP_LE_OQ));
            if (!any4(pop)) break;
            take4(top, pop, a);
            take4(a, pop, b);
            b.slot = _mm256_blendv_pd(b.slot, minus1, pop);
            gatherPredecessor4(b, _mm256_and_pd(pop, _mm256_cmp_pd(a.slot, zero, _CMP_GE_OQ)),
                               a.slot, s, lo, sp, /*withH=*/true);
        }
        const __m256d after = _mm256_cmp_pd(top.slot, zero, _CMP_GE_OQ);
        const __m256d start = _mm256_blendv_pd(
            negInf,
            _mm256_mul_pd(_mm256_div_pd(_mm256_sub_pd(hv, top.h), _mm256_sub_pd(pos, top.p)), inv),
            after);
        const size_t row = size_t(i - q.lo) * kLanes, r = row + size_t(base);
        _mm256_storeu_pd(s.link.data() + r, top.slot);
        _mm256_storeu_pd(s.h.data() + r, top.h);
        _mm256_storeu_pd(s.start.data() + r, top.start);
        _mm256_storeu_pd(s.f.data() + r, fv);
        const __m128i feature = _mm_loadu_si128(reinterpret_cast<const __m128i*>(q.feature + in));
        _mm256_storeu_pd(s.feature.data() + r,
                         _mm256_cvtepi32_pd(_mm_xor_si128(feature, featureBias())));
        const Segment4 fresh{_mm256_add_pd(_mm256_set1_pd(double(row)), lanes), pos, hv, start};
        take4(b, push, a);
        take4(a, push, top);
        take4(top, push, fresh);
    }

    const __m256d any = _mm256_cmp_pd(top.slot, zero, _CMP_GE_OQ);
    Segment4 cur = top, prv = a;
    __m256d curF = gather4(inf, s.f.data(), cur.slot, any);
    __m256d curFeature = gather4(_mm256_set1_pd(kNoFeatureBiased), s.feature.data(), cur.slot, any);
    for (int32_t x = q.hi; x >= q.lo; --x) {
        const __m256d xd = _mm256_set1_pd(double(x));
        __m256d moved = zero;
        for (;;) {
            const __m256d down = _mm256_cmp_pd(xd, cur.start, _CMP_LE_OQ);
            if (!any4(down)) break;
            moved = _mm256_or_pd(moved, down);
            take4(cur, down, prv);
            gatherPredecessor4(prv, down, cur.slot, s, lo, sp, /*withH=*/false);
        }
        if (any4(moved)) {
            curF = gather4(curF, s.f.data(), cur.slot, moved);
            curFeature = gather4(curFeature, s.feature.data(), cur.slot, moved);
        }
        const __m256d d = _mm256_sub_pd(_mm256_mul_pd(xd, sp), cur.p);
        const __m256d v = _mm256_blendv_pd(inf, _mm256_add_pd(_mm256_mul_pd(d, d), curF), any);
        const size_t out = size_t(x) * q.outStride + size_t(base);
        _mm256_storeu_pd(q.outValue + out, v);
        _mm_storeu_si128(reinterpret_cast<__m128i*>(q.outFeature + out),
                         _mm_xor_si128(_mm256_cvttpd_epi32(curFeature), featureBias()));
    }
}

#undef METAMER_AVX2

} // namespace

bool laneTransformAvx512(const LaneProblem& q, LaneScratch& s) {
    static const bool supported = __builtin_cpu_supports("avx512f");
    if (!supported) return false;
    if (q.hi < q.lo) return true;
    s.reserve(size_t(q.hi - q.lo + 1));
    transformAvx512(q, s);
    return true;
}

bool laneTransformAvx2(const LaneProblem& q, LaneScratch& s) {
    static const bool supported = __builtin_cpu_supports("avx2");
    if (!supported) return false;
    if (q.hi < q.lo) return true;
    s.reserve(size_t(q.hi - q.lo + 1));
    transformAvx2(q, s, /*base=*/0);
    transformAvx2(q, s, /*base=*/4);
    return true;
}

bool laneTransformVector(const LaneProblem& q, LaneScratch& s) {
    return laneTransformAvx512(q, s) || laneTransformAvx2(q, s);
}

namespace {
bool hasAvx512Tiles() {
    static const bool supported =
        __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl");
    return supported;
}
} // namespace

void rowsToLanes(const RowsToLanes& j) {
    if (hasAvx512Tiles())
        rowsToLanesAvx512(j);
    else
        rowsToLanesScalar(j);
}

void lanesToRows(const LanesToRows& j) {
    if (hasAvx512Tiles())
        lanesToRowsAvx512(j);
    else
        lanesToRowsScalar(j);
}

#else

bool laneTransformAvx512(const LaneProblem&, LaneScratch&) {
    return false;
}

bool laneTransformAvx2(const LaneProblem&, LaneScratch&) {
    return false;
}

bool laneTransformVector(const LaneProblem&, LaneScratch&) {
    return false;
}

void rowsToLanes(const RowsToLanes& j) {
    rowsToLanesScalar(j);
}

void lanesToRows(const LanesToRows& j) {
    lanesToRowsScalar(j);
}

#endif

} // namespace detail
} // namespace metamer
