/// @file HalftoneInput.h
/// @brief What `metamer halftone` reads, slice by slice, as HalftoneSlices (docs/halftone.md):
///  - a surface.vdb with tone grids: slices come from the slice stream, tones from
///    PayloadTable::tone (no per-voxel copy);
///  - a volume.vdb (metamer:format "volume") with grids distance, object and tone_c … tone_gamma;
///  - a slice-stack folder (manifest.json, format "metamer slice stack") with channels object,
///    distance, tone_c … tone_gamma.
#pragma once

#include <metamer/halftone/LayeredHalftoner.h>

#include <glm/vec3.hpp>

#include <memory>
#include <string>

namespace metamer {

class HalftoneInput {
public:
    /// Opens path and validates its header; slices [zBegin, zEnd) will be read (a surface is
    /// streamed over exactly that range). Throws InputError naming path and the problem (not a
    /// supported input, missing grids or channels, no tonal values: "run metamer separate").
    HalftoneInput(const std::string& path, int32_t zBegin, int32_t zEnd);
    ~HalftoneInput();
    HalftoneInput(const HalftoneInput&) = delete;
    HalftoneInput& operator=(const HalftoneInput&) = delete;

    /// "surface", "volume" or "slice stack".
    const std::string& kind() const;
    glm::ivec3 dims() const;
    glm::dvec3 voxelSize() const;
    glm::dvec3 originMm() const;

    /// Reads slice z into buffer slot 0 or 1; the view stays valid until that slot is read
    /// again. Slices must come in ascending order from zBegin (contiguous for a surface).
    /// Throws InputError naming the file (and slice) on damaged data.
    HalftoneSlice read(int32_t z, int slot);

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

} // namespace metamer
