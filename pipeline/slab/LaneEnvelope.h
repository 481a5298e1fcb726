/// @file LaneEnvelope.h
/// @brief Eight independent 1D squared Euclidean distance transforms with a feature index at
/// once (detail): Felzenszwalb & Huttenlocher's lower envelope of parabolas (docs/design.md
/// §"Lower envelope of parabolas") run in the eight lanes of an AVX-512 register, or of two AVX2
/// registers (as two independent groups of four lanes), with a scalar twin that gives the same
/// bits; the vector version is chosen at run time from what the CPU has.
///
/// Input: positions i = lo..hi along the transform axis, eight lanes each, value f (mm², +∞ or
/// NaN: no site) at f[i·stride + lane] and its feature at feature[i·stride + lane]. Output: for
/// every position and lane, min over the lane's sites j of ((i − j)·spacing)² + f_j and that
/// site's feature, at out[i·outStride + lane]; +∞ and kNoFeature where a lane has no site.
///
/// Why lanes: a scalar envelope loses most of its time to mispredicted pop and segment
/// branches, whose outcome differs from row to row. Eight rows (or columns) side by side share
/// their positions, so the pop test of all eight is one vector compare and the loop runs only
/// while some lane still pops. The envelope is kept without scatters: every lane pushes at the
/// same position i, so the segment records are stored whole at row i of a small
/// position-major buffer, and a lane's envelope is the linked list from its top segment down
/// through the predecessors. The output is filled downwards from hi, walking that list. Each
/// segment's start is computed once, at its push, from the predecessor it keeps for life.
///
/// Arithmetic (all three versions, operation for operation, no fused multiply-add): p = i·spacing,
/// h = f + p²; the top segment k (predecessor k−1) is popped while
/// (h − h_k)·(p_k − p_{k−1}) ≤ (h_k − h_{k−1})·(p − p_k), i.e. while the new parabola is lowest
/// from where segment k starts (ties: the new one replaces it). Segment k starts after
/// t_k = (h_k − h_{k−1}) / (p_k − p_{k−1}) · 1 / (2·spacing) (lattice units); position x belongs
/// to the highest segment k with t_k < x (a position exactly at t_k keeps segment k − 1), and
/// its value is (x·spacing − p_k)² + f_k.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace metamer {
namespace detail {

inline constexpr int kLanes = 8;
inline constexpr uint32_t kNoFeature = std::numeric_limits<uint32_t>::max();

/// Per-thread buffers of a lane transform over up to n positions (position-major, 8 lanes,
/// index (i − lo)·8 + lane). The scalar twin keeps each segment's own record there (position
/// of its predecessor, the predecessor's h, its f, feature and start); the vector versions its
/// predecessor's slot, h and start (so that one round of gathers gives the next segment down)
/// and its own f and feature (AVX2: feature − 2³¹, for its signed conversions).
struct LaneScratch {
    std::vector<double> link, h, f, feature, start;
    void reserve(size_t n) {
        if (link.size() >= n * kLanes) return;
        for (std::vector<double>* v : {&link, &h, &f, &feature, &start})
            v->assign(n * kLanes, 0.0);
    }
};

/// Arguments of one lane transform; pointers address position 0 (not lo).
struct LaneProblem {
    const double* f = nullptr; ///< f[i·stride + lane], mm²
    const uint32_t* feature = nullptr;
    size_t stride = kLanes;
    double* outValue = nullptr; ///< outValue[i·outStride + lane], mm²
    uint32_t* outFeature = nullptr;
    size_t outStride = kLanes;
    int32_t lo = 0, hi = -1; ///< positions lo..hi (inclusive)
    double spacing = 1.0;    ///< mm between positions
};

/// The scalar twin: lane by lane, the same operations as the vector version.
void laneTransformScalar(const LaneProblem& problem, LaneScratch& scratch);

/// The AVX-512F version; returns false (and does nothing) where the CPU or the build lacks it.
bool laneTransformAvx512(const LaneProblem& problem, LaneScratch& scratch);

/// The AVX2 version; returns false (and does nothing) where the CPU or the build lacks it.
bool laneTransformAvx2(const LaneProblem& problem, LaneScratch& scratch);

/// The widest vector version the CPU has (AVX-512F, else AVX2); returns false (and does
/// nothing) where it has neither.
bool laneTransformVector(const LaneProblem& problem, LaneScratch& scratch);

/// The vector version where the CPU has it, else the scalar one (equal results).
inline void laneTransform(const LaneProblem& problem, LaneScratch& scratch) {
    if (!laneTransformVector(problem, scratch)) laneTransformScalar(problem, scratch);
}

/// Eight rows of a row-major plane into position-major lanes for a transform along the rows:
/// lane r of position x (at x·8 + r) takes values[r·stride + x] and features[r·stride + x]
/// for x in [x0, x1], r < count; lanes r ≥ count take +∞ and kNoFeature. With AVX-512 it
/// moves whole 8 × 8 tiles (register transposes), so it also reads and writes the positions
/// of the end tiles outside [x0, x1]: the rows and the lane buffers must hold x up to
/// (x1 | 7). Same values either way.
struct RowsToLanes {
    const double* values = nullptr;
    const uint32_t* features = nullptr;
    size_t stride = 0;
    int count = 0;
    int32_t x0 = 0, x1 = -1;
    double* laneValues = nullptr;
    uint32_t* laneFeatures = nullptr;
};
void rowsToLanes(const RowsToLanes& job);

/// The way back, for the voxels a track owns: for rows r < count and x in [from[r], to[r]]
/// where owner[r·stride + x] == id, distance[r·stride + x] = √float(lane value) and
/// payload[r·stride + x] = the lane's feature; every other voxel is left as it is. The AVX-512
/// version reads the lanes by whole tiles (positions up to (max to) | 7 must exist) but
/// touches the rows only inside the ranges. Same bits either way.
struct LanesToRows {
    const double* laneValues = nullptr;
    const uint32_t* laneFeatures = nullptr;
    const int32_t* owner = nullptr;
    float* distance = nullptr;
    uint32_t* payload = nullptr;
    size_t stride = 0;
    const int32_t* from = nullptr; ///< per row: first x (from > to: none)
    const int32_t* to = nullptr;   ///< per row: last x
    int count = 0;
    int32_t id = 0;
};
void lanesToRows(const LanesToRows& job);

/// The scalar versions of the two, for tests and CPUs without AVX-512.
void rowsToLanesScalar(const RowsToLanes& job);
void lanesToRowsScalar(const LanesToRows& job);

} // namespace detail
} // namespace metamer
