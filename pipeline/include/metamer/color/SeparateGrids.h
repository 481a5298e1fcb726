/// @file SeparateGrids.h
/// @brief `metamer separate` on files: RGBA → CMYKγ tone grids (tone_c … tone_gamma, 0..1) on
/// a surface.vdb, a volume.vdb or a slice stack, through a Separator.
#pragma once

#include <metamer/color/Separator.h>
#include <metamer/io/SurfaceVolume.h>

#include <string>

namespace metamer {

/// Sets volume.tone from its color and alpha grids: each surface voxel is mapped once, in one
/// array call. If the volume already has tone grids (voxelize's raw "cmykg" tones), only the
/// surface voxels whose tone is < 0 (kNoTone) are separated and the others keep their tones,
/// as `metamer print` does. Deterministic for any thread count. Returns the number of voxels
/// mapped.
size_t separateSurface(SurfaceVolume& volume, const Separator& separator);

/// volume.vdb (grids color, alpha) → the same grids and metadata plus the five tone grids,
/// written atomically. Returns the number of voxels mapped.
size_t separateVolumeFile(const std::string& input, const std::string& output,
                          const Separator& separator, const std::string& commandLine);

/// A slice stack with channels R, G, B, A → the same stack with channels tone_c … tone_gamma
/// added (0 where the voxel is empty: object 0, when the stack has an object channel).
/// Returns the number of voxels mapped.
size_t separateSliceStack(const std::string& input, const std::string& output,
                          const Separator& separator, const std::string& producer);

} // namespace metamer
