/// @file PlaneEvents.h
/// @brief A sparse grid's z-planes stored as their changes (detail): for every slice z, the
/// columns (x, y) whose value differs from slice z − 1, with the new value. The slice stream
/// keeps the owner and solid planes this way instead of holding the object and solid.<ID>
/// grids: memory follows the surface (a column changes value only where it crosses a
/// boundary), not the depth, and a slice costs the changes it holds.
///
/// Built from a tree slab by slab in ascending z (so a file can be read in clipped slabs):
/// the first slice of a slab and every 8-aligned slice (where tiles may start or end) are read
/// whole through the PlaneReader; the 7 slices after an 8-aligned one differ only inside
/// leaves (tiles of every level are 8-aligned in z), so only leaf rows are compared there.
#pragma once

#include "PlaneReader.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

namespace metamer {
namespace detail {

/// T is the stored value type (int32_t for owners, uint8_t for solid membership); the trees
/// appended may hold any value type convertible to it.
template <typename T> class PlaneEvents {
public:
    /// Starts an empty record of a W × H × D volume whose planes are all 0.
    void reset(int32_t width, int32_t height, int32_t depth) {
        mWidth = width;
        mHeight = height;
        mSliceStart.assign(size_t(depth) + 1, 0);
        mColumn.clear();
        mValue.clear();
        mCurrent.assign(size_t(width) * size_t(height), T(0));
        mNextZ = 0;
        mBox[0] = mBox[2] = INT32_MAX;
        mBox[1] = mBox[3] = INT32_MIN;
    }

    /// Appends slices [z0, z1] read from tree (which must hold their values: a whole grid or a
    /// clip that covers them). Slices must be appended in ascending order without gaps.
    template <typename TreeT> void append(const TreeT& tree, int32_t z0, int32_t z1) {
        using V = typename TreeT::ValueType;
        using Reader = PlaneReader<TreeT>;
        Reader reader;
        tbb::enumerable_thread_specific<std::vector<std::pair<uint32_t, T>>> found;
        std::vector<T> plane(mCurrent.size());
        const size_t W = size_t(mWidth);
        // Only where this tree can be nonzero, or an earlier slab left a nonzero value, can a
        // column change: whole planes are read and compared there (a small object's solid in a
        // large print costs its own rectangle per slice, not the print's).
        using Clip = typename Reader::Clip;
        auto empty = [](const Clip& c) { return c.x0 > c.x1 || c.y0 > c.y1; };
        Clip box = Reader::support(tree, {0, mWidth - 1, 0, mHeight - 1});
        const Clip held{mBox[0], mBox[1], mBox[2], mBox[3]};
        if (!empty(held))
            box = empty(box) ? held
                             : Clip{std::min(box.x0, held.x0), std::max(box.x1, held.x1),
                                    std::min(box.y0, held.y0), std::max(box.y1, held.y1)};
        if (empty(box)) { // all zero, as before: no event
            for (int32_t z = z0; z <= z1; ++z)
                mSliceStart[size_t(z) + 1] = uint32_t(mColumn.size());
            mNextZ = z1 + 1;
            return;
        }
        for (int32_t z = z0; z <= z1; ++z) {
            const bool whole = z == z0 || (z & 7) == 0;
            reader.collect(tree, z, box);
            for (auto& f : found)
                f.clear();
            T* cur = mCurrent.data();
            if (whole) {
                T* p = plane.data();
                for (int32_t y = box.y0; y <= box.y1; ++y)
                    std::fill(p + size_t(y) * W + size_t(box.x0),
                              p + size_t(y) * W + size_t(box.x1) + 1, T(0));
                tbb::parallel_for(size_t(0), reader.itemCount(), [&](size_t k) {
                    reader.run(
                        k,
                        [&](int32_t x0, int32_t x1, int32_t y, V v) {
                            std::fill(p + size_t(y) * W + size_t(x0),
                                      p + size_t(y) * W + size_t(x1) + 1, T(v));
                        },
                        [&](int32_t x0, int32_t y, const V* v, int32_t n) {
                            for (int32_t i = 0; i < n; ++i)
                                p[size_t(y) * W + size_t(x0 + i)] = T(v[i]);
                        });
                });
                tbb::parallel_for(box.y0, box.y1 + 1, [&](int32_t y) {
                    auto& local = found.local();
                    for (size_t c = size_t(y) * W + size_t(box.x0),
                                e = size_t(y) * W + size_t(box.x1);
                         c <= e; ++c)
                        if (p[c] != cur[c]) local.emplace_back(uint32_t(c), p[c]);
                });
            } else {
                tbb::parallel_for(size_t(0), reader.itemCount(), [&](size_t k) {
                    auto& local = found.local();
                    reader.run(
                        k, [](int32_t, int32_t, int32_t, V) {},
                        [&](int32_t x0, int32_t y, const V* v, int32_t n) {
                            const size_t c = size_t(y) * W + size_t(x0);
                            for (int32_t i = 0; i < n; ++i)
                                if (T(v[i]) != cur[c + size_t(i)])
                                    local.emplace_back(uint32_t(c + size_t(i)), T(v[i]));
                        });
                });
            }
            // One event per changed column; sorted by column so the record does not depend
            // on the threads' order.
            std::vector<std::pair<uint32_t, T>> all;
            for (auto& f : found)
                all.insert(all.end(), f.begin(), f.end());
            std::sort(all.begin(), all.end(),
                      [](const auto& a, const auto& b) { return a.first < b.first; });
            for (const auto& [c, v] : all) {
                mColumn.push_back(c);
                mValue.push_back(v);
                cur[c] = v;
                if (v != T(0)) includeColumn(c);
            }
            mSliceStart[size_t(z) + 1] = uint32_t(mColumn.size());
        }
        mNextZ = z1 + 1;
    }

    /// The whole record of a volume given as runs along z per column instead of a tree:
    /// column c = y·W + x holds runs[columnStart[c] .. columnStart[c + 1]), ascending and
    /// disjoint, each with slices [z0, z1) and a value id (0 elsewhere). The same record as
    /// append() over all slices of a tree holding those values; finished.
    template <typename Run>
    void assignRuns(int32_t width, int32_t height, int32_t depth,
                    const std::vector<uint32_t>& columnStart, const std::vector<Run>& runs) {
        reset(width, height, depth);
        // Calls emit(z, column, value) for every change, columns ascending.
        auto changes = [&](auto emit) {
            for (size_t c = 0; c + 1 < columnStart.size(); ++c) {
                T current = T(0);
                int32_t end = 0;
                for (uint32_t r = columnStart[c]; r < columnStart[c + 1]; ++r) {
                    const int32_t z0 = std::max(runs[r].z0, 0), z1 = std::min(runs[r].z1, depth);
                    if (z0 >= z1) continue;
                    if (current != T(0) && z0 > end) emit(end, c, T(0)), current = T(0);
                    if (T(runs[r].id) != current)
                        emit(z0, c, T(runs[r].id)), current = T(runs[r].id);
                    end = z1;
                }
                if (current != T(0) && end < depth) emit(end, c, T(0));
            }
        };
        changes([&](int32_t z, size_t, T) { ++mSliceStart[size_t(z) + 1]; });
        for (size_t z = 0; z + 1 < mSliceStart.size(); ++z)
            mSliceStart[z + 1] += mSliceStart[z];
        mColumn.resize(mSliceStart.back());
        mValue.resize(mSliceStart.back());
        std::vector<uint32_t> next(mSliceStart.begin(), mSliceStart.end() - 1);
        changes([&](int32_t z, size_t c, T v) {
            const uint32_t e = next[size_t(z)]++;
            mColumn[e] = uint32_t(c);
            mValue[e] = v;
            if (v != T(0)) includeColumn(c);
        });
        mNextZ = depth;
        mCurrent = std::vector<T>();
    }

    /// Ends the record; slices never appended stay equal to the last appended one.
    void finish() {
        for (size_t z = size_t(std::max(mNextZ, 0)) + 1; z < mSliceStart.size(); ++z)
            mSliceStart[z] = uint32_t(mColumn.size());
        mCurrent = std::vector<T>(); // only needed while appending
        mColumn.shrink_to_fit();
        mValue.shrink_to_fit();
    }

    /// Events of slice z: columns and values in [begin(z), end(z)).
    uint32_t begin(int32_t z) const { return mSliceStart[size_t(z)]; }
    uint32_t end(int32_t z) const { return mSliceStart[size_t(z) + 1]; }
    uint32_t column(uint32_t e) const { return mColumn[e]; }
    T value(uint32_t e) const { return mValue[e]; }

    /// Inclusive x0, x1, y0, y1 of the columns that are ever nonzero (x0 > x1: none).
    const int32_t* nonzeroColumns() const { return mBox; }

    /// Bytes held.
    size_t memoryBytes() const {
        return mSliceStart.capacity() * 4 + mColumn.capacity() * 4 + mValue.capacity() * sizeof(T);
    }

private:
    /// Widens the box of ever-nonzero columns to column c = y·W + x.
    void includeColumn(size_t c) {
        const int32_t x = int32_t(c % size_t(mWidth)), y = int32_t(c / size_t(mWidth));
        mBox[0] = std::min(mBox[0], x);
        mBox[1] = std::max(mBox[1], x);
        mBox[2] = std::min(mBox[2], y);
        mBox[3] = std::max(mBox[3], y);
    }

    int32_t mWidth = 0, mHeight = 0, mNextZ = 0;
    std::vector<uint32_t> mSliceStart; // D + 1
    std::vector<uint32_t> mColumn;
    std::vector<T> mValue;
    std::vector<T> mCurrent; // the last appended plane
    int32_t mBox[4] = {INT32_MAX, INT32_MIN, INT32_MAX, INT32_MIN};
};

} // namespace detail
} // namespace metamer
