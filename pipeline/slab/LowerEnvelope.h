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
/// test (the new intersection is at or before s_k) compares such fractions by
/// cross-multiplication (all denominators are > 0). Ties: a new parabola meeting the top at
/// exactly s_k replaces it, and a lattice position exactly at s_{k+1} keeps segment k (the
/// smaller position). Rows are independent, so equal inputs give equal outputs whatever the
/// thread count.
///
/// Speed: the hot loops keep the envelope's top and array pointers in locals (an Envelope
/// value, a returned top) so that stores elsewhere in the caller's loop (bytes, ints) cannot
/// force the compiler to reload them; the output is written segment by segment (fill), a
/// branch-free inner loop per segment.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

namespace metamer {
namespace detail {

/// The arrays of one envelope (not owning); copy it into a local before a hot loop.
struct Envelope {
    double* p;         ///< segment's site position (mm)
    double* h;         ///< f + p² (mm²)
    double* f;         ///< the site's value (mm²)
    uint32_t* feature; ///< the site's feature

    /// Adds the parabola ((· − x)·spacing)² + f at position p = x·spacing above every site so
    /// far; top is the last segment (−1 when empty); returns the new top.
    int push(int top, double pos, double value, uint32_t feat) const {
        const double hv = value + pos * pos;
        int k = top;
        // Pop segment k while the new parabola is lowest from where k starts: s(k, new) ≤ s_k.
        while (k > 0 && (hv - h[k]) * (p[k] - p[k - 1]) <= (h[k] - h[k - 1]) * (pos - p[k]))
            --k;
        ++k;
        p[k] = pos;
        h[k] = hv;
        f[k] = value;
        feature[k] = feat;
        return k;
    }

    /// Calls out(x, transform (mm²), feature) for every lattice position x in [x0, x1] in
    /// ascending order, one segment at a time (one division per segment).
    template <typename Out>
    void fill(int top, double spacing, int32_t x0, int32_t x1, Out&& out) const {
        int32_t x = x0;
        const double inv = 1.0 / (2.0 * spacing);
        for (int k = 0; k <= top && x <= x1; ++k) {
            int32_t end = x1;
            if (k < top) {
                // s_{k+1} in lattice units; segment k covers the x up to it (ties included).
                const double t = (h[k + 1] - h[k]) / (p[k + 1] - p[k]) * inv;
                if (t < double(x)) continue;
                if (t < double(x1)) end = int32_t(std::floor(t));
            }
            const double pk = p[k], fk = f[k];
            const uint32_t feat = feature[k];
            for (; x <= end; ++x) {
                const double d = double(x) * spacing - pk;
                out(x, d * d + fk, feat);
            }
        }
    }
};

/// Storage for one envelope of up to n sites.
class EnvelopeStore {
public:
    void reserve(size_t n) {
        if (mCapacity >= n) return;
        mCapacity = n;
        mValues.assign(3 * (n + 1), 0.0);
        mFeatures.assign(n + 1, 0u);
    }
    Envelope arrays() {
        double* b = mValues.data();
        return {b, b + (mCapacity + 1), b + 2 * (mCapacity + 1), mFeatures.data()};
    }

private:
    std::vector<double> mValues; // p, h, f: n + 1 each
    std::vector<uint32_t> mFeatures;
    size_t mCapacity = 0;
};

} // namespace detail
} // namespace metamer
