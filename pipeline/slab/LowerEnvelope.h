/// @file LowerEnvelope.h
/// @brief The 1D squared Euclidean distance transform with a feature index: Felzenszwalb &
/// Huttenlocher's lower envelope of parabolas (ALGORITHMS.md §2), in physical units (detail).
///
/// Sites are lattice positions x (pushed in strictly ascending order) with finite values f and
/// a feature (payload index); the transform at lattice position x is
/// min over sites ((x − x_j)·spacing)² + f_j, and its feature is the minimising site's.
/// Only finite sites may be pushed: an infinite one would make an intersection ∞ − ∞.
///
/// Division-free building: segment k of the envelope starts where its parabola meets that of
/// segment k − 1, at s_k = (h_k − h_{k−1}) / (2 (p_k − p_{k−1})) with h = f + p², and the pop
/// test (the new intersection is at or before s_k) and the query step (x lies beyond s_{k+1})
/// compare such fractions by cross-multiplication (all denominators are > 0). Ties: a query
/// exactly at s_{k+1} keeps segment k (the smaller position), and a new parabola meeting the
/// top at exactly s_k replaces it. Rows are independent, so equal inputs give equal outputs
/// whatever the thread count.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace metamer {
namespace detail {

/// One envelope: begin(), push() in ascending x, then either fill() over a range or finish()
/// and query() in ascending x.
class LowerEnvelope {
public:
    /// Room for n sites.
    void reserve(size_t n) {
        if (mCapacity >= n) return;
        mCapacity = n;
        mStore.assign(3 * (n + 2), 0.0);
        mFeatureStore.assign(n + 2, 0u);
        mP = mStore.data();
        mH = mP + (n + 2);
        mF = mH + (n + 2);
        mFeature = mFeatureStore.data();
    }

    /// Starts an empty envelope; spacing is the voxel size along the axis (mm).
    void begin(double spacing) {
        mSpacing = spacing;
        mTop = -1;
    }

    bool empty() const { return mTop < 0; }

    /// Adds the parabola ((· − x)·spacing)² + f; x above every x pushed so far, f finite (mm²).
    void push(int32_t x, double f, uint32_t feature) {
        const double p = double(x) * mSpacing, h = f + p * p;
        int k = mTop;
        // Pop segment k while the new parabola is lowest from where k starts: s(k, new) ≤ s_k.
        while (k > 0 && (h - mH[k]) * (mP[k] - mP[k - 1]) <= (mH[k] - mH[k - 1]) * (p - mP[k]))
            --k;
        ++k;
        mP[k] = p;
        mH[k] = h;
        mF[k] = f;
        mFeature[k] = feature;
        mTop = k;
    }

    /// Calls out(x, transform (mm²), feature) for every lattice position x in [x0, x1] in
    /// ascending order, segment by segment: best where segments are long (few, low sites).
    template <typename Out> void fill(int32_t x0, int32_t x1, Out&& out) const {
        int32_t x = x0;
        for (int k = 0; k <= mTop && x <= x1; ++k) {
            int32_t end = x1;
            if (k < mTop) {
                // s_{k+1} in lattice units; segment k covers the x up to it (ties included).
                const double t = (mH[k + 1] - mH[k]) / (2.0 * mSpacing * (mP[k + 1] - mP[k]));
                if (t < double(x)) continue;
                if (t < double(x1)) end = int32_t(std::floor(t));
            }
            const double p = mP[k], f = mF[k];
            const uint32_t feature = mFeature[k];
            for (; x <= end; ++x) {
                const double d = double(x) * mSpacing - p;
                out(x, d * d + f, feature);
            }
        }
    }

    /// Ends the pushes before query(): a sentinel segment that no query passes.
    void finish() {
        mP[mTop + 1] = mP[mTop] + 1.0;
        mH[mTop + 1] = std::numeric_limits<double>::infinity();
        mCursor = 0;
    }

    /// The transform at lattice position x (mm²) and its feature; x ascending between calls:
    /// best where segments are short and the queries few.
    double query(int32_t x, uint32_t& feature) {
        const double p = double(x) * mSpacing;
        int c = mCursor;
        while (mH[c + 1] - mH[c] < 2.0 * p * (mP[c + 1] - mP[c]))
            ++c;
        mCursor = c;
        feature = mFeature[c];
        const double d = p - mP[c];
        return d * d + mF[c];
    }

private:
    std::vector<double> mStore; // P, H, F: n + 2 each (the top's sentinel)
    std::vector<uint32_t> mFeatureStore;
    size_t mCapacity = 0;
    double* mP = nullptr; // segment's site position (mm)
    double* mH = nullptr; // f + p²
    double* mF = nullptr; // f (mm²)
    uint32_t* mFeature = nullptr;
    double mSpacing = 1.0;
    int mTop = -1; // last segment
    int mCursor = 0;
};

} // namespace detail
} // namespace metamer
