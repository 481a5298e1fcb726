/// @file SliceStackWriter.h
/// @brief Writing a slice stack (docs/design.md §"Files between the stages"): a folder with
/// manifest.json and one image per slice in ascending z — OpenEXR for numeric channels. The folder
/// is assembled under a temporary name and renamed by finish(), so an interrupted run leaves
/// nothing that looks complete.
#pragma once

#include <metamer/core/AtomicOutput.h>

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace metamer {

/// One channel of a slice image.
struct SliceChannel {
    std::string name;     ///< e.g. "distance"
    bool integer = false; ///< stored as 32-bit unsigned integers, else 32-bit float
};

class SliceStackWriter {
public:
    /// Starts the stack at folder (which must not be a file). `producer` records the tool and
    /// command line; `extra` is merged into the manifest.
    SliceStackWriter(const std::string& folder, glm::ivec3 dims, glm::dvec3 voxelSize,
                     glm::dvec3 originMm, std::vector<SliceChannel> channels,
                     const std::string& producer, nlohmann::json extra = nlohmann::json::object());

    /// Writes slice z: channel c of pixel (x, y) at channels[c][y * W + x]. Integer channels
    /// take uint32 data, float channels float data, passed as raw pointers in channel order.
    void writeSlice(int32_t z, const std::vector<const void*>& channels);

    /// Writes the manifest (with the slice range written) and renames the folder into place.
    void finish();

private:
    AtomicOutput mOutput;
    glm::ivec3 mDims;
    glm::dvec3 mVoxel, mOrigin;
    std::vector<SliceChannel> mChannels;
    std::string mProducer;
    nlohmann::json mExtra;
    int32_t mFirst = INT32_MAX, mLast = INT32_MIN;
    int64_t mCount = 0;
};

/// The file name of slice z inside a stack: "slice_000042.exr".
std::string sliceFileName(int32_t z);

} // namespace metamer
