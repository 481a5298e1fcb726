// Layered vector error diffusion and white → clear (docs/halftone.md). The hot loops are
// templates over the tone source, so neither a virtual call nor a copy per voxel is needed.
#include <metamer/halftone/LayeredHalftoner.h>

#include <metamer/core/Error.h>
#include <metamer/core/Hash.h>
#include <metamer/slab/SliceStream.h>

#include "DeepRow.h"

#include <immintrin.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>
#include <vector>

namespace metamer {

namespace {

using detail::kNotNear;

/// materialProbabilities, inlinable in the per-voxel loop (the library is position
/// independent, so the exported function is called, not inlined, by default).
inline std::array<float, 5> probabilities(const std::array<float, 5>& tone) {
    const float s = tone[0] + tone[1] + tone[2] + tone[3];
    if (s <= 1.0f) return {tone[0], tone[1], tone[2], tone[3], 1.0f - s};
    return {tone[0] / s, tone[1] / s, tone[2] / s, tone[3] / s, 0.0f};
}

/// Tones through the slice stream's payload index.
struct PayloadTones {
    const uint32_t* payload;
    const std::array<float, 5>* table;
    static constexpr bool kPrechecked = true; // process() checks the whole table once
    bool has(size_t i) const { return payload[i] != kNoPayload; }
    float gamma(size_t i) const { return table[payload[i]][4]; }
    std::array<float, 5> tone(size_t i) const { return table[payload[i]]; }
};

/// Tones as five planar arrays.
struct PlanarTones {
    std::array<const float*, 5> plane;
    static constexpr bool kPrechecked = false;
    bool has(size_t) const { return true; }
    float gamma(size_t i) const { return plane[4][i]; }
    std::array<float, 5> tone(size_t i) const {
        return {plane[0][i], plane[1][i], plane[2][i], plane[3][i], plane[4][i]};
    }
};

bool inUnit(float v) {
    return v >= 0.0f && v <= 1.0f;
} // false for NaN too

/// A maximal run of voxels of one layer in a row, x0 … x1 inclusive.
struct Run {
    int32_t x0, x1;
    uint8_t layer;
};

/// Per slice: the layer of every voxel, per row the runs of near voxels (so a layer's
/// traversal touches only its own voxels, not the whole chord of the object) and the x span of
/// non-empty voxels (so empty space costs a memset).
struct LayerMap {
    int32_t z = std::numeric_limits<int32_t>::min();
    std::vector<uint8_t> layer;
    // object · 256 + layer per voxel (0 outside the rows' object spans): equal keys are the
    // same layer of the same object, one load per error-filter tap.
    std::vector<uint32_t> key;
    // [y]: the row's runs grouped by layer, ascending x within a layer; capacity kept between
    // slices. Layer l's runs of row y are runs[y][first[y·(L+1) + l] … first[y·(L+1) + l + 1]),
    // so a layer's traversal does not scan the other layers' runs.
    std::vector<std::vector<Run>> runs;
    std::vector<uint32_t> first;
    std::vector<int32_t> objLo, objHi; // [y]; objLo > objHi: an empty row
};

/// For every i < n with threshold[i] ≠ 0: out[i] = clear if mix64(plane[i] ^ z) >> 11 <
/// threshold[i], else white; other out[i] stay. plane[i] = mix64(mix64(mix64(seed) ^ x) ^ y)
/// of the row's voxels, so the expression is hashVoxel(x, y, z, seed) (core/Hash.h).
/// Branch-free, so it vectorises.
#define METAMER_SELECT_CLEAR_BODY                                                                  \
    for (int32_t i = 0; i < n; ++i) {                                                              \
        const uint64_t k = mix64(plane[i] ^ z) >> 11;                                              \
        const uint8_t mat = k < threshold[i] ? clear : white;                                      \
        out[i] = threshold[i] ? mat : out[i];                                                      \
    }

void selectClearGeneric(const uint64_t* plane, const uint64_t* threshold, int32_t n, uint32_t z,
                        uint8_t white, uint8_t clear, uint8_t* out) {
    METAMER_SELECT_CLEAR_BODY
}

// AVX-512 has a 64-bit vector multiply (vpmullq), so eight hashes run at once: the deep
// interior of a translucent object (γ > t) needs one hash per voxel. AVX2 builds it from
// 32-bit products, four at once.
__attribute__((target("avx512f,avx512dq,avx512vl,avx512bw"))) void
selectClearAvx512(const uint64_t* plane, const uint64_t* threshold, int32_t n, uint32_t z,
                  uint8_t white, uint8_t clear, uint8_t* out) {
    METAMER_SELECT_CLEAR_BODY
}

__attribute__((target("avx2"))) void selectClearAvx2(const uint64_t* plane,
                                                     const uint64_t* threshold, int32_t n,
                                                     uint32_t z, uint8_t white, uint8_t clear,
                                                     uint8_t* out) {
    METAMER_SELECT_CLEAR_BODY
}

#undef METAMER_SELECT_CLEAR_BODY

using detail::cpuHasAvx2;
using detail::cpuHasAvx512;

void selectClear(const uint64_t* plane, const uint64_t* threshold, int32_t n, uint32_t z,
                 uint8_t white, uint8_t clear, uint8_t* out) {
    if (cpuHasAvx512())
        selectClearAvx512(plane, threshold, n, z, white, clear, out);
    else if (cpuHasAvx2())
        selectClearAvx2(plane, threshold, n, z, white, clear, out);
    else
        selectClearGeneric(plane, threshold, n, z, white, clear, out);
}

/// layer[x] for x < n: the layer of a near voxel (object ≠ 0, d < d_near), min(L − 1,
/// ⌊max(0, d) / h⌋) in the same double operations as one voxel at a time, else kNotNear; and
/// key[x] = object[x] · 256 + layer[x], so the error filter's taps test layer and object with
/// one load. Returns the OR of the objects' top 8 bits (nonzero: an ID the key cannot hold).
/// Branch-free, so it vectorises: the layer map touches every voxel of the object's row span.
#define METAMER_LAYER_ROW_BODY                                                                     \
    uint32_t high = 0;                                                                             \
    for (int32_t x = 0; x < n; ++x) {                                                              \
        const double d = distance[x];                                                              \
        /* ≥ 0 and NaN-free after the max; the min keeps the conversion in range (d may be       \
           infinite); a d < d_near gives at most L after truncation, clamped to L − 1 as         \
           the min does before it. */                                                              \
        const double c = std::min(std::max(0.0, d) * invH, maxLayer);                              \
        const uint8_t l = uint8_t(int32_t(c));                                                     \
        const uint8_t v = (object[x] != 0) & (d < dNear) ? l : kNotNear;                           \
        layer[x] = v;                                                                              \
        key[x] = uint32_t(object[x]) << 8 | v;                                                     \
        high |= uint32_t(object[x]) >> 24;                                                         \
    }                                                                                              \
    return high;

uint32_t layerRowGeneric(const int32_t* object, const float* distance, int32_t n, double invH,
                         double dNear, double maxLayer, uint8_t* layer, uint32_t* key) {
    METAMER_LAYER_ROW_BODY
}

__attribute__((target("avx512f,avx512dq,avx512vl,avx512bw"))) uint32_t
layerRowAvx512(const int32_t* object, const float* distance, int32_t n, double invH, double dNear,
               double maxLayer, uint8_t* layer, uint32_t* key) {
    METAMER_LAYER_ROW_BODY
}

__attribute__((target("avx2"))) uint32_t
layerRowAvx2(const int32_t* object, const float* distance, int32_t n, double invH, double dNear,
             double maxLayer, uint8_t* layer, uint32_t* key){METAMER_LAYER_ROW_BODY}

#undef METAMER_LAYER_ROW_BODY

uint32_t layerRow(const int32_t* object, const float* distance, int32_t n, double invH,
                  double dNear, double maxLayer, uint8_t* layer, uint32_t* key) {
    if (cpuHasAvx512())
        return layerRowAvx512(object, distance, n, invH, dNear, maxLayer, layer, key);
    if (cpuHasAvx2()) return layerRowAvx2(object, distance, n, invH, dNear, maxLayer, layer, key);
    return layerRowGeneric(object, distance, n, invH, dNear, maxLayer, layer, key);
}

/// First x ≥ x of row with layer[x] ≠ kNotNear, or end (8 bytes per step).
inline int32_t nextNear(const uint8_t* layer, int32_t x, int32_t end) {
    for (; x + 8 <= end; x += 8) {
        uint64_t v;
        std::memcpy(&v, layer + x, 8);
        v = ~v; // little-endian: the lowest nonzero byte is the first near voxel
        if (v) return x + __builtin_ctzll(v) / 8;
    }
    while (x < end && layer[x] == kNotNear)
        ++x;
    return x;
}

/// First x' ≥ x with layer[x'] ≠ layer[x], or end (8 bytes per step: runs end at
/// unpredictable places, so one branch per voxel mispredicts often).
inline int32_t runEnd(const uint8_t* layer, int32_t x, int32_t end) {
    const uint64_t l = 0x0101010101010101ull * layer[x];
    for (; x + 8 <= end; x += 8) {
        uint64_t v;
        std::memcpy(&v, layer + x, 8);
        v ^= l; // little-endian: the lowest nonzero byte is the first other layer
        if (v) return x + __builtin_ctzll(v) / 8;
    }
    while (x < end && layer[x] == uint8_t(l))
        ++x;
    return x;
}

/// Pass 1 of a row span of empty and deep voxels with payload tones, without branches:
/// out[k] = 0 if empty, else white (near voxels too; the layers overwrite them later), and
/// threshold[k] = the deep threshold of the voxel's payload if it is deep (not near, finite
/// distance, a payload), else 0. Returns whether any threshold is nonzero.
#define METAMER_DEEP_ROW_BODY                                                                      \
    uint64_t any = 0;                                                                              \
    for (int32_t k = 0; k < n; ++k) {                                                              \
        const float d = distance[k];                                                               \
        const uint32_t p = payload[k];                                                             \
        /* Masks, not short-circuits: deep voxels and the others alternate at the near shell. */   \
        const uint32_t solid = 0u - uint32_t(object[k] != 0);                                      \
        const uint32_t deep = solid & (0u - uint32_t(layer[k] == kNotNear)) &                      \
                              (0u - uint32_t(d - d == 0.0f)) /* finite */ &                        \
                              (0u - uint32_t(p != kNoPayload));                                    \
        /* An unconditional load (entry 0 exists) of the threshold, then masked. */                \
        const uint64_t t = payloadThreshold[p & deep] & (uint64_t(0) - (deep & 1u));               \
        threshold[k] = t;                                                                          \
        any |= t;                                                                                  \
        out[k] = uint8_t(white & solid);                                                           \
    }                                                                                              \
    return any != 0;

bool deepRowThresholdsGeneric(const uint8_t* layer, const int32_t* object, const float* distance,
                              const uint32_t* payload, const uint64_t* payloadThreshold, int32_t n,
                              uint8_t white, uint64_t* threshold, uint8_t* out) {
    METAMER_DEEP_ROW_BODY
}

__attribute__((target("avx2"))) bool
deepRowThresholdsAvx2(const uint8_t* layer, const int32_t* object, const float* distance,
                      const uint32_t* payload, const uint64_t* payloadThreshold, int32_t n,
                      uint8_t white, uint64_t* threshold, uint8_t* out) {
    METAMER_DEEP_ROW_BODY
}

#undef METAMER_DEEP_ROW_BODY

bool deepRowThresholds(const uint8_t* layer, const int32_t* object, const float* distance,
                       const uint32_t* payload, const uint64_t* payloadThreshold, int32_t n,
                       uint8_t white, uint64_t* threshold, uint8_t* out) {
    if (cpuHasAvx2())
        return deepRowThresholdsAvx2(layer, object, distance, payload, payloadThreshold, n, white,
                                     threshold, out);
    return deepRowThresholdsGeneric(layer, object, distance, payload, payloadThreshold, n, white,
                                    threshold, out);
}

/// The white → clear threshold of the last γ seen near the surface (see clearAt).
struct NearClear {
    float gamma = -1.0f;
    uint64_t threshold = 0;
};

/// Four floats in one SSE register (GCC/Clang vector extension).
typedef float Vec4 __attribute__((vector_size(16)));

/// An in-slice or next-slice neighbour offset and its nominal weight.
struct Tap {
    int dx, dy;
    float weight;
};

} // namespace

HalftoneSlice HalftoneSlice::fromStream(const Slice& slice,
                                        const std::vector<std::array<float, 5>>& tones,
                                        uint64_t tableVersion) {
    HalftoneSlice s;
    s.z = slice.z;
    s.object = slice.object.data();
    s.distance = slice.distance.data();
    s.payload = slice.payload.data();
    s.toneTable = tones.data();
    s.toneTableSize = tones.size();
    s.toneTableVersion = tableVersion;
    return s;
}

double whiteToClearProbability(double gamma, bool nearSurface, double t) {
    return nearSurface ? std::min(t, gamma) / t : std::max(0.0, gamma - t) / (1.0 - t);
}

std::array<float, 5> materialProbabilities(const std::array<float, 5>& tone) {
    return probabilities(tone);
}

struct LayeredHalftoner::Impl {
    HalftoneOptions opt;
    std::string printerName;
    int32_t width, height, depth;
    size_t sliceVoxels;
    double layerMm;   // layer thickness, mm
    int layerCount;   // layers
    uint8_t index[5]; // C, M, Y, K, W material indices
    uint8_t clear;
    // Filter: in-slice taps relative to the traversal direction (dx is multiplied by it) and
    // next-slice taps; weights already scaled by physical offset and the β split.
    std::array<Tap, 4> inSlice;
    std::array<Tap, 9> nextSlice;
    ptrdiff_t inOffset[2][4]; // inSlice as index offsets, for dir = +1 and −1
    ptrdiff_t nextOffset[9];  // nextSlice as index offsets
    float crossShare;         // β
    // mix64(mix64(mix64(seed) ^ x) ^ y) at y·W + x: core/Hash.h's first three steps, so a
    // voxel's hash is one mix64 away (8 B per column, W·H·8 in all).
    std::vector<uint64_t> hashPlane;
    LayerMap maps[2];
    std::vector<float> errCur, errNext; // 4 floats per voxel: C, M, Y, K (white = −sum)
    int32_t lastZ = std::numeric_limits<int32_t>::min();
    const std::array<float, 5>* checkedTable = nullptr;
    size_t checkedSize = 0;
    uint64_t checkedVersion = 0;
    // Per payload of thresholdTable: the deep white → clear threshold (0: never clear), so
    // the deep pass needs one gather per voxel instead of a γ and a τ.
    std::vector<uint64_t> payloadThreshold;
    const std::array<float, 5>* thresholdTable = nullptr;
    size_t thresholdSize = 0;
    uint64_t thresholdVersion = 0;
    bool uniformThreshold = false; // all of payloadThreshold is payloadThreshold[0]

    void preparePayloadThresholds(const std::array<float, 5>* table, size_t size,
                                  uint64_t version) {
        if (table == thresholdTable && size == thresholdSize && version == thresholdVersion) return;
        payloadThreshold.resize(size);
        const double t = opt.threshold;
        float lastGamma = -1.0f;
        uint64_t threshold = 0;
        for (size_t k = 0; k < size; ++k) {
            const float g = table[k][4];
            if (g != lastGamma) { // as fillDeep computes it, once per run of equal γ
                lastGamma = g;
                threshold = g > t ? deepThreshold(g) : 0;
            }
            payloadThreshold[k] = threshold;
        }
        // One threshold for every payload (one γ per object, the common case): the deep pass
        // reads no table, whose entries (the feature transform's nearest surface voxels) are
        // scattered over the whole surface.
        uniformThreshold = !payloadThreshold.empty() &&
                           std::all_of(payloadThreshold.begin(), payloadThreshold.end(),
                                       [&](uint64_t v) { return v == payloadThreshold[0]; });
        thresholdTable = table;
        thresholdSize = size;
        thresholdVersion = version;
    }

    /// u(x, y, z) < τ with u = uniformAtVoxel(x, y, z, seed) = k / 2^53, computed from the
    /// hash plane, as k < ⌈τ 2^53⌉ (threshold53): exact, and τ is computed once per γ.
    bool clearAt(int32_t x, int32_t y, int32_t z, uint64_t threshold) const {
        const uint64_t v = mix64(hashPlane[size_t(y) * size_t(width) + size_t(x)] ^ uint32_t(z));
        return (v >> 11) < threshold;
    }
    static uint64_t threshold53(double tau) {
        return tau >= 1.0   ? uint64_t(1) << 53
               : tau <= 0.0 ? 0
                            : uint64_t(std::ceil(tau * 9007199254740992.0));
    }

    /// ⌈τ(γ, deep) 2^53⌉ (2^53 when τ ≥ 1: always clear).
    uint64_t deepThreshold(float g) const {
        return threshold53(whiteToClearProbability(g, false, opt.threshold));
    }

    void prepareMap(const HalftoneSlice& s, LayerMap& m) const {
        m.z = s.z;
        m.layer.resize(sliceVoxels);
        m.key.resize(sliceVoxels);
        m.runs.resize(size_t(height));
        m.first.resize(size_t(height) * size_t(layerCount + 1));
        m.objLo.resize(size_t(height));
        m.objHi.resize(size_t(height));
    }

    void buildMap(const HalftoneSlice& s, LayerMap& m) const {
        prepareMap(s, m);
        tbb::parallel_for(tbb::blocked_range<int32_t>(0, height, 16),
                          [&](const tbb::blocked_range<int32_t>& rows) {
                              buildMapRows(s, m, rows.begin(), rows.end());
                          });
    }

    /// Rows [y0, y1) of the layer map of s (after prepareMap): the row's span of non-empty
    /// voxels, outside it kNotNear by memset, inside it the branch-free layerRow, then the
    /// runs found by skipping 8 non-near voxels per step (the deep core of an object), then
    /// grouped by layer (a counting sort, stable in x).
    void buildMapRows(const HalftoneSlice& s, LayerMap& m, int32_t y0, int32_t y1) const {
        const double invH = 1.0 / layerMm, dNear = opt.nearDepthMm,
                     maxLayer = double(layerCount - 1);
        std::vector<Run> found;
        std::vector<uint32_t> count(size_t(layerCount) + 1);
        for (int32_t y = y0; y < y1; ++y) {
            const size_t row = size_t(y) * size_t(width);
            std::vector<Run>& runs = m.runs[size_t(y)];
            uint32_t* first = m.first.data() + size_t(y) * size_t(layerCount + 1);
            runs.clear();
            std::fill(first, first + layerCount + 1, 0u);
            const int32_t* object = s.object + row;
            uint8_t* layer = m.layer.data() + row;
            uint32_t* key = m.key.data() + row;
            // Four IDs per test across the empty ends of the row.
            int32_t lo = 0, hi = width - 1;
            while (lo + 4 <= width &&
                   (object[lo] | object[lo + 1] | object[lo + 2] | object[lo + 3]) == 0)
                lo += 4;
            while (lo < width && object[lo] == 0)
                ++lo;
            if (lo == width) {
                std::memset(layer, kNotNear, size_t(width));
                std::memset(key, 0, size_t(width) * sizeof *key);
                m.objLo[size_t(y)] = std::numeric_limits<int32_t>::max();
                m.objHi[size_t(y)] = -1;
                continue;
            }
            while (hi >= lo + 3 &&
                   (object[hi] | object[hi - 1] | object[hi - 2] | object[hi - 3]) == 0)
                hi -= 4;
            while (object[hi] == 0)
                --hi;
            std::memset(layer, kNotNear, size_t(lo));
            std::memset(layer + hi + 1, kNotNear, size_t(width - 1 - hi));
            std::memset(key, 0, size_t(lo) * sizeof *key);
            std::memset(key + hi + 1, 0, size_t(width - 1 - hi) * sizeof *key);
            if (layerRow(object + lo, s.distance + row + size_t(lo), hi - lo + 1, invH, dNear,
                         maxLayer, layer + lo, key + lo) != 0)
                throw InputError("slice " + std::to_string(s.z) +
                                 " has an object ID outside 1 … 16777215");
            found.clear();
            std::fill(count.begin(), count.end(), 0u);
            for (int32_t x = nextNear(layer, lo, hi + 1); x <= hi; x = nextNear(layer, x, hi + 1)) {
                const uint8_t l = layer[x];
                const int32_t x0 = x;
                x = runEnd(layer, x, hi + 1);
                found.push_back({x0, x - 1, l});
                ++count[l];
            }
            for (int l = 0; l < layerCount; ++l)
                first[l + 1] = first[l] + count[size_t(l)];
            runs.resize(found.size());
            std::copy(first, first + layerCount, count.begin()); // next free place per layer
            for (const Run& r : found)
                runs[count[r.layer]++] = r;
            m.objLo[size_t(y)] = lo;
            m.objHi[size_t(y)] = hi;
        }
    }

    /// Empty and deep voxels of rows [y0, y1): 0, or white / clear by τ deep. Returns false on
    /// a bad γ. Empty row ends are a memset; τ is computed once per payload run (neighbouring
    /// deep voxels mostly share their nearest surface voxel).
    template <typename Tones>
    bool fillDeep(const HalftoneSlice& s, const LayerMap& m, const Tones& tones, int32_t y0,
                  int32_t y1, uint8_t* out) const {
        const double t = opt.threshold;
        bool good = true;
        std::vector<uint64_t> rowThreshold(static_cast<size_t>(width));
        for (int32_t y = y0; y < y1; ++y) {
            const size_t row = size_t(y) * size_t(width);
            const int32_t lo = m.objLo[size_t(y)], hi = m.objHi[size_t(y)];
            if (lo > hi) {
                std::memset(out + row, 0, size_t(width));
                continue;
            }
            std::memset(out + row, 0, size_t(lo));
            std::memset(out + row + size_t(hi) + 1, 0, size_t(width - 1 - hi));
            if constexpr (std::is_same_v<Tones, PayloadTones>) {
                // γ was range-checked with the whole table (process()).
                const size_t at = row + size_t(lo);
                const int32_t span = hi - lo + 1;
                if (uniformThreshold && payloadThreshold[0] == 0) { // never clear
                    for (int32_t k = 0; k < span; ++k)
                        out[at + size_t(k)] = s.object[at + size_t(k)] != 0 ? index[4] : 0;
                    continue;
                }
                const bool gatherable =
                    payloadThreshold.size() <= size_t(std::numeric_limits<int32_t>::max());
                if (uniformThreshold || gatherable) {
                    detail::DeepRow r;
                    r.layer = m.layer.data() + at;
                    r.object = s.object + at;
                    r.distance = s.distance + at;
                    r.payload = tones.payload + at;
                    r.plane = hashPlane.data() + at;
                    r.payloadThreshold = payloadThreshold.data();
                    r.threshold = uniformThreshold ? payloadThreshold[0] : 0;
                    r.n = span;
                    r.z = uint32_t(s.z);
                    r.white = index[4];
                    r.clear = clear;
                    r.out = out + at;
                    if (detail::deepRowVector(r)) continue;
                }
                if (deepRowThresholds(m.layer.data() + row + size_t(lo),
                                      s.object + row + size_t(lo), s.distance + row + size_t(lo),
                                      tones.payload + row + size_t(lo), payloadThreshold.data(),
                                      hi - lo + 1, index[4], rowThreshold.data() + lo,
                                      out + row + size_t(lo)))
                    selectClear(hashPlane.data() + row + size_t(lo), rowThreshold.data() + lo,
                                hi - lo + 1, uint32_t(s.z), index[4], clear,
                                out + row + size_t(lo));
                continue;
            }
            // u < τ with u = k / 2^53 (k the hash's top 53 bits) ⇔ k < ⌈τ 2^53⌉: an integer
            // threshold per γ, exact. Pass 1 finds the voxels that need a hash and their
            // thresholds; pass 2 hashes the row span in vector registers and selects.
            float lastGamma = -1.0f;
            uint64_t threshold = 0;
            bool anyHash = false;
            const uint8_t white = index[4];
            for (int32_t x = lo; x <= hi; ++x) {
                const size_t i = row + size_t(x);
                rowThreshold[size_t(x)] = 0;
                if (m.layer[i] != kNotNear) continue;
                if (s.object[i] == 0) {
                    out[i] = 0;
                    continue;
                }
                out[i] = white;
                // No surface (infinite distance) or no payload: white, no tone needed.
                if (std::isfinite(s.distance[i]) && tones.has(i)) {
                    const float g = tones.gamma(i);
                    good &= inUnit(g);
                    if (g != lastGamma) {
                        lastGamma = g;
                        threshold = g > t ? deepThreshold(g) : 0;
                    }
                    rowThreshold[size_t(x)] = threshold;
                    anyHash |= threshold != 0;
                }
            }
            if (anyHash)
                selectClear(hashPlane.data() + row + size_t(lo), rowThreshold.data() + lo,
                            hi - lo + 1, uint32_t(s.z), white, clear, out + row + size_t(lo));
        }
        return good;
    }

    /// Error diffusion of layer l over slice s (serpentine rows), error into errCur (this
    /// slice) and errNext (the next slice, of map nm, if any). Returns false on a bad tone.
    template <typename Tones>
    bool diffuseLayer(int l, const HalftoneSlice& s, const LayerMap& m, const Tones& tones,
                      const LayerMap* nm, uint8_t* out) {
        // errNext is zero here: every voxel zeroes its errCur entry once read (diffuseVoxel),
        // and only near voxels' entries are ever written, so the error array the swap in
        // process() makes errNext is all zero without a pass of its own.
        bool good = true;
        NearClear near;
        for (int32_t y = 0; y < height; ++y) {
            const uint32_t* first = m.first.data() + size_t(y) * size_t(layerCount + 1) + l;
            if (first[0] == first[1]) continue;
            const Run* begin = m.runs[size_t(y)].data() + first[0];
            const Run* end = m.runs[size_t(y)].data() + first[1];
            // Serpentine, with the phase shifted per layer and slice so neighbouring layers
            // and slices do not share a scan direction.
            const int dir = ((y + s.z + l) & 1) ? -1 : 1;
            // A run off the slice border needs no per-voxel border test.
            const bool innerRow = y > 0 && y < height - 1;
            if (dir > 0) {
                for (const Run* r = begin; r != end; ++r) {
                    const bool inner = innerRow && r->x0 > 0 && r->x1 < width - 1;
                    for (int32_t x = r->x0, x1 = r->x1; x <= x1; ++x) {
                        prefetchTone(tones, y, x + kToneAhead);
                        good &= diffuseVoxel(x, y, dir, inner, s, m, tones, nm, near, out);
                    }
                }
            } else {
                for (const Run* r = end; r != begin;) {
                    --r;
                    const bool inner = innerRow && r->x0 > 0 && r->x1 < width - 1;
                    for (int32_t x = r->x1, x0 = r->x0; x >= x0; --x) {
                        prefetchTone(tones, y, x - kToneAhead);
                        good &= diffuseVoxel(x, y, dir, inner, s, m, tones, nm, near, out);
                    }
                }
            }
        }
        return good;
    }

    /// Payload tones of near voxels are scattered over a table of the whole surface (20 B per
    /// surface voxel, larger than the caches): fetch the tone of the voxel kToneAhead further
    /// along the row early (a voxel of the row, maybe not of the layer; a hint only).
    static constexpr int32_t kToneAhead = 8;
    template <typename Tones> void prefetchTone(const Tones& tones, int32_t y, int32_t x) const {
        if constexpr (std::is_same_v<Tones, PayloadTones>) {
            // Without branches (conditional moves): the row ends and the voxels without a
            // payload come and go along the row. A clamped x or payload 0 is a harmless hint.
            const int32_t xc = std::min(std::max(x, 0), width - 1);
            const uint32_t p = tones.payload[size_t(y) * size_t(width) + size_t(xc)];
            __builtin_prefetch(&tones.table[p != kNoPayload ? p : 0u]);
        }
    }

    /// One near-surface voxel: choose its material, pass on its error. False on a bad tone.
    /// innerRun: the voxel's run lies off the slice border (no border tests needed).
    template <typename Tones>
    __attribute__((always_inline)) inline bool
    diffuseVoxel(int32_t x, int32_t y, int dir, bool innerRun, const HalftoneSlice& s,
                 const LayerMap& m, const Tones& tones, const LayerMap* nm, NearClear& near,
                 uint8_t* out) {
        bool good = true;
        const double t = opt.threshold;
        {
            {
                const size_t i = size_t(y) * size_t(width) + size_t(x);
                const uint32_t key = m.key[i];
                const std::array<float, 5> tone = tones.tone(i);
                if (!Tones::kPrechecked)
                    for (float v : tone)
                        good &= inUnit(v);
                const std::array<float, 5> p = probabilities(tone);
                float* e = &errCur[4 * i];
                float a[5] = {p[0] + e[0], p[1] + e[1], p[2] + e[2], p[3] + e[3],
                              p[4] - (e[0] + e[1] + e[2] + e[3])};
                // Read for the last time (no later voxel sends error back here): zero it, so
                // the array is all zero when it becomes the next slice's errNext.
                std::memset(e, 0, 4 * sizeof(float));
                // The first largest a[k], by conditional moves: which material wins varies
                // from voxel to voxel, so a branch per comparison mispredicts often.
                int best = 0;
                float bestA = a[0];
                for (int k = 1; k < 5; ++k) {
                    const int larger = -int(a[k] > bestA); // all ones or zero
                    best ^= (best ^ k) & larger;
                    bestA = a[k] > bestA ? a[k] : bestA; // maxss
                }
                uint8_t mat = index[best];
                if (best == 4 && tone[4] > 0.0f) {
                    if (tone[4] != near.gamma) {
                        near.gamma = tone[4];
                        near.threshold = threshold53(whiteToClearProbability(tone[4], true, t));
                    }
                    if (near.threshold > (uint64_t(1) << 53) - 1 ||
                        clearAt(x, y, s.z, near.threshold))
                        mat = clear;
                }
                out[i] = mat;
                a[best] -= 1.0f;
                // The error a − onehot goes to the not-yet-visited same-layer, same-object
                // neighbours in the slice (conserved: renormalised over those that exist).
                // The next slice gets β (p − onehot), which averages to zero wherever a slice
                // reproduces its tone: it pushes the next slice's dots away from this one's
                // without draining this slice (error pushed upward would leave a layer's first
                // slice, which receives none from below, almost without dots, like the first
                // row of a Floyd–Steinberg image). Only a voxel with no neighbour in its slice
                // sends its whole error up.
                float q5[5] = {p[0], p[1], p[2], p[3], p[4]};
                q5[best] -= 1.0f;
                float* inTarget[4];
                float inWeight[4];
                float* upTarget[9];
                float upWeight[9];
                int nIn = 0, nUp = 0;
                float totalIn = 0.0f, totalUp = 0.0f;
                // Away from the slice border (almost every voxel) the taps need no bounds
                // test: precomputed index offsets, in the same tap order as the border path.
                const bool interior =
                    innerRun || (x > 0 && x < width - 1 && y > 0 && y < height - 1);
                if (interior) {
                    const ptrdiff_t* off = inOffset[dir > 0 ? 0 : 1];
                    for (int k = 0; k < 4; ++k) {
                        const size_t j = size_t(ptrdiff_t(i) + off[k]);
                        if (m.key[j] != key) continue;
                        inTarget[nIn] = &errCur[4 * j];
                        inWeight[nIn++] = inSlice[size_t(k)].weight;
                        totalIn += inSlice[size_t(k)].weight;
                    }
                    if (nm) {
                        for (int k = 0; k < 9; ++k) {
                            const size_t j = size_t(ptrdiff_t(i) + nextOffset[k]);
                            if (nm->key[j] != key) continue;
                            upTarget[nUp] = &errNext[4 * j];
                            upWeight[nUp++] = nextSlice[size_t(k)].weight;
                            totalUp += nextSlice[size_t(k)].weight;
                        }
                    }
                } else {
                    for (const Tap& tap : inSlice) {
                        const int32_t xx = x + tap.dx * dir, yy = y + tap.dy;
                        if (xx < 0 || xx >= width || yy >= height) continue;
                        const size_t j = size_t(yy) * size_t(width) + size_t(xx);
                        if (m.key[j] != key) continue;
                        inTarget[nIn] = &errCur[4 * j];
                        inWeight[nIn++] = tap.weight;
                        totalIn += tap.weight;
                    }
                    if (nm) {
                        for (const Tap& tap : nextSlice) {
                            const int32_t xx = x + tap.dx, yy = y + tap.dy;
                            if (xx < 0 || xx >= width || yy < 0 || yy >= height) continue;
                            const size_t j = size_t(yy) * size_t(width) + size_t(xx);
                            if (nm->key[j] != key) continue;
                            upTarget[nUp] = &errNext[4 * j];
                            upWeight[nUp++] = tap.weight;
                            totalUp += tap.weight;
                        }
                    }
                }
                // Four components at once (the same single-precision product and sum per
                // component as one at a time, so the bytes do not change).
                auto spread = [](float* const* target, const float* weight, int count, float scale,
                                 const float* e) {
                    Vec4 ev;
                    std::memcpy(&ev, e, sizeof ev);
                    for (int k = 0; k < count; ++k) {
                        const float w = weight[k] * scale;
                        Vec4 q;
                        std::memcpy(&q, target[k], sizeof q);
                        q += Vec4{w, w, w, w} * ev;
                        std::memcpy(target[k], &q, sizeof q);
                    }
                };
                if (nIn > 0) {
                    spread(inTarget, inWeight, nIn, 1.0f / totalIn, a);
                    if (nUp > 0) spread(upTarget, upWeight, nUp, crossShare / totalUp, q5);
                } else if (nUp > 0) {
                    spread(upTarget, upWeight, nUp, 1.0f / totalUp, a);
                } // else: an isolated voxel, its error has nowhere to go
            }
        }
        return good;
    }

    /// Two parallel phases per slice, few enough that the fork-join cost stays small next to
    /// the export tasks of metamer print: (1) blocks of rows of the next slice's layer map
    /// (nextMap, if any) and of this slice's empty and deep voxels; (2) the layers, as parallel
    /// tasks. The deep pass's vectorised select rewrites near voxels' bytes unchanged, so it
    /// must not overlap the layers; each layer runs in its fixed order, so the bytes do not
    /// depend on the thread count.
    template <typename Tones>
    void run(const HalftoneSlice& s, const LayerMap& m, const Tones& tones,
             const HalftoneSlice* next, LayerMap* nextMap, uint8_t* out) {
        constexpr int32_t kRowsPerTask = 16;
        const int blocks = int((height + kRowsPerTask - 1) / kRowsPerTask);
        const int mapTasks = nextMap ? blocks : 0;
        if (nextMap) prepareMap(*next, *nextMap);
        std::vector<char> ok(size_t(layerCount + blocks), 1);
        tbb::parallel_for(0, mapTasks + blocks, [&](int task) {
            const int block = task < mapTasks ? task : task - mapTasks;
            const int32_t y0 = int32_t(block) * kRowsPerTask,
                          y1 = std::min(height, y0 + kRowsPerTask);
            if (task < mapTasks)
                buildMapRows(*next, *nextMap, y0, y1);
            else
                ok[size_t(layerCount + block)] = fillDeep(s, m, tones, y0, y1, out);
        });
        const LayerMap* nm = nextMap;
        tbb::parallel_for(0, layerCount,
                          [&](int l) { ok[size_t(l)] = diffuseLayer(l, s, m, tones, nm, out); });
        if (std::find(ok.begin(), ok.end(), 0) != ok.end())
            throw InputError("slice " + std::to_string(s.z) +
                             " has a tonal value outside [0, 1] (−1 marks a surface voxel "
                             "without tones, one that was not separated)");
    }
};

LayeredHalftoner::LayeredHalftoner(const HalftoneOptions& options, const Printer& printer,
                                   glm::ivec3 dims, glm::dvec3 voxelSize)
    : mImpl(std::make_unique<Impl>()) {
    Impl& impl = *mImpl;
    impl.opt = options;
    impl.printerName = printer.name;
    if (!(dims.x > 0 && dims.y > 0 && dims.z > 0)) throw UsageError("the volume has no voxels");
    if (!(voxelSize.x > 0 && voxelSize.y > 0 && voxelSize.z > 0))
        throw UsageError("the voxel size must be positive");
    impl.width = dims.x;
    impl.height = dims.y;
    impl.depth = dims.z;
    impl.sliceVoxels = size_t(dims.x) * size_t(dims.y);
    // A layer at least one voxel step thick in every direction has no holes under 6-neighbour
    // moves (docs/design.md §"Layers of equal distance").
    impl.layerMm = std::max({voxelSize.x, voxelSize.y, voxelSize.z});
    if (!(options.nearDepthMm > 0) || !std::isfinite(options.nearDepthMm))
        throw UsageError("the near depth must be a positive number of mm");
    const double layers = std::ceil(options.nearDepthMm / impl.layerMm - 1e-9);
    if (layers > 254)
        throw UsageError("a near depth of " + std::to_string(options.nearDepthMm) +
                         " mm makes more than 254 layers of " + std::to_string(impl.layerMm) +
                         " mm");
    impl.layerCount = std::max(1, int(layers));
    if (!(options.threshold > 0 && options.threshold < 1))
        throw UsageError("the threshold must lie strictly between 0 and 1");
    if (options.restartSlices < 1) throw UsageError("restartSlices must be ≥ 1");
    if (!(options.crossSliceShare >= 0 && options.crossSliceShare < 1))
        throw UsageError("the cross-slice share must lie in [0, 1)");
    const MaterialRole roles[5] = {MaterialRole::Cyan, MaterialRole::Magenta, MaterialRole::Yellow,
                                   MaterialRole::Black, MaterialRole::White};
    for (int k = 0; k < 5; ++k)
        impl.index[k] = printer.materialIndex(roles[k]);
    impl.clear = printer.materialIndex(MaterialRole::Clear);
    if (std::find(impl.index, impl.index + 5, 0) != impl.index + 5 || impl.clear == 0)
        throw UsageError("printer '" + printer.name +
                         "' lacks one of the roles cyan, "
                         "magenta, yellow, black, white, clear");

    // Floyd–Steinberg in the slice (7 ahead; 3, 5, 1 on the next row, behind to ahead) and a
    // 3 × 3 binomial on the next slice, each weight divided by the tap's physical length over
    // its index length: on anisotropic voxels error reaches physically near voxels first, and
    // on cubic voxels the filter is exactly FS + binomial. The next-slice term has strength β.
    auto scale = [&](int dx, int dy, int dz) {
        const double idx = std::sqrt(double(dx * dx + dy * dy + dz * dz));
        const glm::dvec3 p(dx * voxelSize.x, dy * voxelSize.y, dz * voxelSize.z);
        return idx / std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
    };
    auto binom = [](int dx, int dy) { return double((2 - std::abs(dx)) * (2 - std::abs(dy))); };
    const int fs[4][3] = {{1, 0, 7}, {-1, 1, 3}, {0, 1, 5}, {1, 1, 1}};
    double sumIn = 0, sumNext = 0;
    for (int k = 0; k < 4; ++k)
        sumIn += fs[k][2] * scale(fs[k][0], fs[k][1], 0);
    for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
            sumNext += binom(dx, dy) * scale(dx, dy, 1);
    const double beta = options.crossSliceShare;
    for (int k = 0; k < 4; ++k)
        impl.inSlice[size_t(k)] = {fs[k][0], fs[k][1],
                                   float(fs[k][2] * scale(fs[k][0], fs[k][1], 0) / sumIn)};
    int t = 0;
    for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
            impl.nextSlice[size_t(t++)] = {dx, dy,
                                           float(binom(dx, dy) * scale(dx, dy, 1) / sumNext)};
    impl.crossShare = float(beta);
    for (int k = 0; k < 4; ++k) {
        const Tap& tap = impl.inSlice[size_t(k)];
        impl.inOffset[0][k] = ptrdiff_t(tap.dy) * impl.width + tap.dx;
        impl.inOffset[1][k] = ptrdiff_t(tap.dy) * impl.width - tap.dx;
    }
    for (int k = 0; k < 9; ++k)
        impl.nextOffset[k] =
            ptrdiff_t(impl.nextSlice[size_t(k)].dy) * impl.width + impl.nextSlice[size_t(k)].dx;

    std::vector<uint64_t> prefix(size_t(impl.width));
    for (int32_t x = 0; x < impl.width; ++x)
        prefix[size_t(x)] = mix64(mix64(options.seed) ^ uint32_t(x));
    impl.hashPlane.resize(impl.sliceVoxels);
    tbb::parallel_for(int32_t(0), impl.height, [&](int32_t y) {
        uint64_t* row = impl.hashPlane.data() + size_t(y) * size_t(impl.width);
        for (int32_t x = 0; x < impl.width; ++x)
            row[x] = mix64(prefix[size_t(x)] ^ uint32_t(y));
    });
    impl.errCur.assign(4 * impl.sliceVoxels, 0.0f);
    impl.errNext.assign(4 * impl.sliceVoxels, 0.0f);
}

LayeredHalftoner::~LayeredHalftoner() = default;

int32_t LayeredHalftoner::bandStart(int32_t z) const {
    return z - z % mImpl->opt.restartSlices;
}

double LayeredHalftoner::layerThicknessMm() const {
    return mImpl->layerMm;
}
int LayeredHalftoner::layerCount() const {
    return mImpl->layerCount;
}

void LayeredHalftoner::process(const HalftoneSlice& current, const HalftoneSlice* next,
                               uint8_t* material) {
    Impl& impl = *mImpl;
    const int32_t z = current.z, R = impl.opt.restartSlices;
    if (z < 0 || z >= impl.depth)
        throw Error("slice " + std::to_string(z) + " is outside the volume");
    const bool restart = z % R == 0;
    if (!restart && z != impl.lastZ + 1)
        throw Error("slice " + std::to_string(z) + " must follow slice " + std::to_string(z - 1) +
                    " or start a band (a multiple of " + std::to_string(R) + ")");
    const bool wantNext = z + 1 < impl.depth && (z + 1) % R != 0;
    if (wantNext && (!next || next->z != z + 1))
        throw Error("slice " + std::to_string(z) + " needs slice " + std::to_string(z + 1) +
                    " as its next slice");
    for (const HalftoneSlice* s : {&current, wantNext ? next : nullptr}) {
        if (!s) continue;
        if (s->payload) {
            if (s->toneTableSize == 0 || !s->toneTable)
                throw MissingTonesError("the surface has no tonal values (tone_c … "
                                        "tone_gamma)");
            if (s->toneTable != impl.checkedTable || s->toneTableSize != impl.checkedSize ||
                s->toneTableVersion != impl.checkedVersion) {
                for (size_t k = 0; k < s->toneTableSize; ++k)
                    for (float v : s->toneTable[k])
                        if (!inUnit(v))
                            throw InputError(
                                "surface voxel " + std::to_string(k) + " has a tonal value " +
                                std::to_string(v) +
                                " outside [0, 1] (−1 marks one without tones: run metamer "
                                "separate first)");
                impl.checkedTable = s->toneTable;
                impl.checkedSize = s->toneTableSize;
                impl.checkedVersion = s->toneTableVersion;
            }
        } else if (std::find(s->tonePlanes.begin(), s->tonePlanes.end(), nullptr) !=
                   s->tonePlanes.end()) {
            throw Error("slice " + std::to_string(s->z) + " has no tonal values");
        }
    }

    // The layer map of this slice was built as the previous call's next slice, if any.
    LayerMap* cur = &impl.maps[0];
    LayerMap* other = &impl.maps[1];
    if (impl.maps[1].z == z) std::swap(cur, other);
    if (cur->z != z || restart) impl.buildMap(current, *cur);
    if (restart) { // errNext too: a slice that threw skipped the swap below
        std::fill(impl.errCur.begin(), impl.errCur.end(), 0.0f);
        std::fill(impl.errNext.begin(), impl.errNext.end(), 0.0f);
    }
    LayerMap* nm = nullptr; // built by run(), alongside this slice's deep voxels
    if (wantNext)
        nm = other;
    else
        other->z = std::numeric_limits<int32_t>::min();

    if (current.payload) {
        impl.preparePayloadThresholds(current.toneTable, current.toneTableSize,
                                      current.toneTableVersion);
        impl.run(current, *cur, PayloadTones{current.payload, current.toneTable},
                 wantNext ? next : nullptr, nm, material);
    } else {
        impl.run(current, *cur, PlanarTones{current.tonePlanes}, wantNext ? next : nullptr, nm,
                 material);
    }
    std::swap(impl.errCur, impl.errNext);
    impl.lastZ = z;
}

nlohmann::json LayeredHalftoner::metadata() const {
    const Impl& impl = *mImpl;
    return {{"halftoner", "layered vector error diffusion"},
            {"near_depth_mm", impl.opt.nearDepthMm},
            {"threshold", impl.opt.threshold},
            {"seed", impl.opt.seed},
            {"restart_slices", impl.opt.restartSlices},
            {"cross_slice_share", impl.opt.crossSliceShare},
            {"layer_thickness_mm", impl.layerMm},
            {"layers", impl.layerCount},
            {"printer", impl.printerName}};
}

} // namespace metamer
