/// @file HalftoneFeed.h
/// @brief The order in which a LayeredHalftoner is fed, owned in one place for `metamer
/// halftone`, `metamer print` and the benchmark, which differ only in where slices come from
/// and where materials go.
///
/// To make slices [first, last) exactly as a full run does, the halftoner is fed every slice
/// from the restart band of `first` on (their error state reaches `first`), each together with
/// the slice after it (where its error may go). So slice z is halftoned when slice z + 1 has
/// arrived, and the input's last slice, which has none, when the feed is finished. Materials
/// of slices before `first` are made and dropped.
#pragma once

#include <metamer/halftone/LayeredHalftoner.h>

#include <cstdint>

namespace metamer {

class HalftoneFeed {
public:
    /// Slices [first, last) of an input of `slices` slices are wanted (last ≤ slices).
    /// @throw UsageError for an empty or out-of-range [first, last).
    HalftoneFeed(LayeredHalftoner& halftoner, int32_t first, int32_t last, int32_t slices);

    /// The slices to feed, in ascending order: [begin(), end()). end() is last + 1 where
    /// that slice exists (the last wanted slice's look-ahead), else `slices`.
    int32_t begin() const { return mBegin; }
    int32_t end() const { return mEnd; }
    /// The wanted slices.
    int32_t first() const { return mFirst; }
    int32_t last() const { return mLast; }

    /// Feeds slice `slice.z`, the next of [begin(), end()). If that completes the slice before
    /// it, halftones that one into material (W × H) and returns its z if it is wanted; returns
    /// −1 otherwise. The previous slice's arrays must stay valid until this call returns.
    /// @throw Error for a slice out of order; what LayeredHalftoner::process throws.
    int32_t feed(const HalftoneSlice& slice, uint8_t* material);
    /// After the last slice: halftones it into material if it had no look-ahead (it is the
    /// input's last slice) and returns its z if it is wanted; −1 otherwise.
    /// @throw Error if slices are missing.
    int32_t finish(uint8_t* material);

private:
    LayeredHalftoner& mHalftoner;
    int32_t mFirst, mLast, mBegin, mEnd;
    int32_t mNext;           ///< the slice feed() expects
    HalftoneSlice mPrevious; ///< the slice fed last, not yet halftoned
};

} // namespace metamer
