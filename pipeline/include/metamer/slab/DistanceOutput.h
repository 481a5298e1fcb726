/// @file DistanceOutput.h
/// @brief The distance stage as a whole (what `metamer distance` calls): a surface.vdb streamed
/// slice by slice (SliceStream) into a volume.vdb or a slice stack, with the output written on
/// a second thread while the stream computes the next slices.
///
/// Concurrency: one consumer thread takes finished slices in z order from a few reused buffers
/// (so memory is bounded by that many slices) and builds the output; in-order consumption keeps
/// the bytes deterministic. A volume.vdb is built one leaf layer (8 slices) at a time, as
/// sparse grids held until they are written; a slice stack holds nothing between slices.
#pragma once

#include <metamer/slab/SliceStream.h>

#include <cstdint>
#include <string>

namespace metamer {

struct DistanceOutputResult {
    int32_t zBegin = 0, zEnd = 0;   ///< the slices computed
    glm::ivec3 dims{0};             ///< the surface's W, H, D
    uint64_t ownedVoxels = 0;       ///< owned voxels in those slices
    uint64_t surfaceVoxels = 0;     ///< entries of the payload table
    uint64_t streamMemoryBytes = 0; ///< SliceStream::memoryBytes
    uint64_t volumeMemoryBytes = 0; ///< the volume.vdb's grids before writing (0: a stack)
    double readSeconds = 0;         ///< reading the surface's grids
    double distanceSeconds = 0;     ///< the surface pass and the slices, without reading
    double outputSeconds = 0;       ///< the consumer's busy time and the final write

    /// W · H · slices.
    uint64_t boundingBoxVoxels() const {
        return uint64_t(dims.x) * uint64_t(dims.y) * uint64_t(zEnd - zBegin);
    }
};

/// Streams `input` (a surface.vdb) over options' slice range into `output`: a slice stack
/// (manifest.json and one OpenEXR per slice with channels object, distance, R, G, B, A and,
/// if the surface has tones, tone_c … tone_gamma) when `toStack`, else a volume.vdb with
/// grids distance (mm), object, color, alpha (and the tone grids), with `commandLine` in the
/// outputs' metadata. Written atomically; reports progress per slice (core/Progress.h).
/// @throw InputError naming input for a damaged surface or a range beyond its slices.
DistanceOutputResult writeDistances(const std::string& input, const std::string& output,
                                    bool toStack, const SliceStreamOptions& options,
                                    const std::string& commandLine);

} // namespace metamer
