/// @file LowerEnvelope.h
/// @brief The 1D squared Euclidean distance transform with a feature index: Felzenszwalb &
/// Huttenlocher's lower envelope of parabolas (ALGORITHMS.md §2), in physical units.
///
/// Sites are lattice positions pos[j] (strictly ascending) with finite values f[j]; the
/// transform at a lattice position x is min_j ((x − pos[j])·spacing)² + f[j], and the feature
/// is the minimising site. Only finite sites may be given: an infinite one would make the
/// intersection ∞ − ∞. Ties are resolved by the fixed scan order (the envelope keeps the
/// earlier site where two parabolas meet exactly at a query), so equal inputs give equal
/// outputs whatever the thread count.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

namespace metamer {
namespace detail {

/// Scratch for one 1D transform, sized once per thread for the longest row or column.
class LowerEnvelope {
public:
    void reserve(size_t n) {
        if (mSite.size() < n) {
            mSite.resize(n);
            mFrom.resize(n + 1);
            mPos.resize(n);
            mH.resize(n);
        }
    }

    /// Builds the envelope of n ≥ 1 sites: positions in lattice units (ascending), their values
    /// f (mm², finite), spacing in mm. The arrays must stay valid until the queries are done.
    void build(const int32_t* pos, const double* f, int n, double spacing) {
        reserve(size_t(n));
        mSpacing = spacing;
        mF = f;
        constexpr double kInf = std::numeric_limits<double>::infinity();
        // h = f + P² turns the intersection of two parabolas into one subtraction.
        for (int j = 0; j < n; ++j) {
            const double p = double(pos[j]) * spacing;
            mPos[size_t(j)] = p;
            mH[size_t(j)] = f[j] + p * p;
        }
        int k = 0;
        mSite[0] = 0;
        mFrom[0] = -kInf;
        for (int q = 1; q < n; ++q) {
            const double pq = mPos[size_t(q)], hq = mH[size_t(q)];
            double s;
            for (;;) {
                const int r = mSite[size_t(k)];
                s = (hq - mH[size_t(r)]) / (2.0 * (pq - mPos[size_t(r)]));
                // mFrom[0] = −∞ ends the loop: s is finite for finite sites.
                if (s > mFrom[size_t(k)]) break;
                --k;
            }
            ++k;
            mSite[size_t(k)] = q;
            mFrom[size_t(k)] = s;
        }
        mSegments = k + 1;
        mFrom[size_t(mSegments)] = kInf;
        mCursor = 0;
    }

    /// The transform at lattice position x (mm²) and the index of its site; queries must come in
    /// ascending x after build().
    double query(int32_t x, int& site) {
        const double p = double(x) * mSpacing;
        while (mFrom[size_t(mCursor) + 1] < p) ++mCursor;
        site = mSite[size_t(mCursor)];
        const double d = p - mPos[size_t(site)];
        return d * d + mF[site];
    }

private:
    std::vector<int> mSite;     // envelope segment → site index
    std::vector<double> mFrom;  // where segment k starts to be the lowest (mm); mFrom[0] = −∞
    std::vector<double> mPos;   // site positions (mm)
    std::vector<double> mH;     // f + pos²
    const double* mF = nullptr;
    double mSpacing = 1.0;
    int mSegments = 0;
    int mCursor = 0;
};

} // namespace detail
} // namespace metamer
