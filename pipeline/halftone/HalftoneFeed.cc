// The halftoner's feed order (HalftoneFeed.h).
#include <metamer/halftone/HalftoneFeed.h>

#include <metamer/core/Error.h>

#include <string>

namespace metamer {

HalftoneFeed::HalftoneFeed(LayeredHalftoner& halftoner, int32_t first, int32_t last, int32_t slices)
    : mHalftoner(halftoner), mFirst(first), mLast(last) {
    if (first < 0 || last <= first || last > slices)
        throw UsageError("slices " + std::to_string(first) + ".." + std::to_string(last - 1) +
                         " are not within the input's 0.." + std::to_string(slices - 1));
    mBegin = halftoner.bandStart(first);
    mEnd = last < slices ? last + 1 : slices;
    mNext = mBegin;
}

int32_t HalftoneFeed::feed(const HalftoneSlice& slice, uint8_t* material) {
    if (mNext >= mEnd || slice.z != mNext)
        throw Error("HalftoneFeed: fed slice " + std::to_string(slice.z) + " where slice " +
                    (mNext < mEnd ? std::to_string(mNext) : std::string("none")) + " was due");
    const bool havePrevious = mNext > mBegin;
    const HalftoneSlice previous = mPrevious;
    mPrevious = slice;
    ++mNext;
    if (!havePrevious) return -1;
    mHalftoner.process(previous, &slice, material);
    return previous.z >= mFirst ? previous.z : -1;
}

int32_t HalftoneFeed::finish(uint8_t* material) {
    if (mNext != mEnd)
        throw Error("HalftoneFeed: the feed ended at slice " + std::to_string(mNext) + ", before " +
                    std::to_string(mEnd));
    // The last slice fed is the last wanted one only when no look-ahead follows it.
    if (mEnd != mLast) return -1;
    mHalftoner.process(mPrevious, nullptr, material);
    mNext = mEnd + 1;
    return mPrevious.z >= mFirst ? mPrevious.z : -1;
}

} // namespace metamer
