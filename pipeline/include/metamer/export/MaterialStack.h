/// @file MaterialStack.h
/// @brief Material volumes (docs/design.md §"Files between the stages"): one material index per
/// voxel, written and read slice by slice, as a material slice stack (a folder of RGBA PNGs) or a
/// material.vdb.
///
/// A material index is 0 for empty, else i + 1 for materials[i] of the volume's material table
/// (for the default J750 printer: 1 C, 2 M, 3 Y, 4 K, 5 W, 6 T). The table travels with the data
/// (display RGBA and name per material), so a reader needs no printer description.
///
/// Formats (docs/formats.md, "Material volumes"):
///  - **material slice stack**, a folder: `manifest.json` (format "metamer material slices",
///    size, voxel_size_mm, origin_mm, materials [{index, name, rgba}], first_slice, last_slice,
///    slice_count, slice_file_pattern "slice_%06d.png", command_line, metadata) and one 8-bit
///    4-channel (RGBA, never palette) PNG per slice whose pixel (x, y) is the display RGBA of
///    voxel (x, y, z)'s material; empty is (0, 0, 0, 0). No time stamps: equal bytes for equal
///    data.
///  - **material.vdb**: an Int32 grid `material` (background 0 = empty, inactive; uniform
///    regions as tiles), on the print transform (io/SurfaceVolume.h printTransform), file
///    metadata metamer:format "materials", metamer:materials (JSON array as in the manifest),
///    metamer:metadata (JSON object), metamer:voxel_size_mm, metamer:origin_mm, metamer:dims,
///    metamer:z_range (first, last + 1), metamer:command_line, metamer:version. With preview
///    grids also Float `density` (material display alpha / 255 on material voxels) and Vec3s
///    `color` (display RGB, linearised from sRGB), which Blender's Principled Volume and
///    Houdini's volume shaders show without setup.
/// A path ending in ".vdb" means material.vdb, anything else a slice-stack folder.
#pragma once

#include <metamer/halftone/LayeredHalftoner.h>
#include <metamer/halftone/Printer.h>

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace metamer {

/// One material of a volume's table; its index in voxels is its position in the table + 1.
struct MaterialInfo {
    std::string name;            ///< e.g. "VeroCyan-V" or "C"
    std::array<uint8_t, 4> rgba; ///< display colour, sRGB 0..255 and alpha (must be unique and
                                 ///< not (0,0,0,0), which means empty in a slice stack)
};

/// What a material volume is: its bounding box, transform and material table.
struct MaterialVolumeInfo {
    glm::ivec3 dims{0};                  ///< W, H, D voxels of the print's bounding box
    glm::dvec3 voxelSize{0.0};           ///< mm
    glm::dvec3 originMm{0.0};            ///< minimum corner of voxel (0, 0, 0), mm
    std::vector<MaterialInfo> materials; ///< index i + 1 in voxels; at most 255 entries
    /// Free-form producer settings recorded with the data (near_depth_mm, threshold, seed,
    /// printer, …); must be a JSON object (or null = none).
    nlohmann::json metadata = nlohmann::json::object();
};

/// The header of a halftoner's output over `dims` from originMm: the printer's materials in
/// its order and, as metadata, the halftoner's settings with the whole printer description
/// under "printer" (what `metamer proof` reads back).
MaterialVolumeInfo halftoneOutputInfo(const LayeredHalftoner& halftoner, const Printer& printer,
                                      glm::ivec3 dims, glm::dvec3 voxelSize, glm::dvec3 originMm);

/// Checks an info before any work: dims > 0, voxel size > 0, 1..255 materials with unique,
/// non-empty display RGBA and non-empty names. Throws UsageError naming `what` and the problem.
void validateMaterialVolumeInfo(const MaterialVolumeInfo& info, const std::string& what);

/// True if path names a material.vdb (ends in ".vdb"), false for a slice-stack folder.
bool isMaterialVdbPath(const std::string& path);

/// Writes a material volume slice by slice. Thread-safe: writeSlice may be called concurrently
/// for different z, in any order, but every z in [zBegin, zEnd) exactly once before finish().
/// The output appears only at finish() (AtomicOutput): an exception or an interrupt before it
/// leaves nothing that looks complete. Memory: a slice stack holds nothing between slices; a
/// material.vdb holds the sparse grid plus at most a few pending 8-slice blocks.
class MaterialSliceWriter {
public:
    /// path: a folder (slice stack) or "*.vdb". commandLine is recorded; previewGrids adds the
    /// density/color grids (material.vdb only; ignored for a slice stack). [zBegin, zEnd) is the
    /// range of slices this output holds (default: the whole volume, zEnd < 0 means info.dims.z).
    MaterialSliceWriter(const std::string& path, const MaterialVolumeInfo& info,
                        const std::string& commandLine, bool previewGrids = false,
                        int32_t zBegin = 0, int32_t zEnd = -1);
    ~MaterialSliceWriter();
    MaterialSliceWriter(const MaterialSliceWriter&) = delete;
    MaterialSliceWriter& operator=(const MaterialSliceWriter&) = delete;

    /// Slice z: material[y * W + x] for voxel (x, y, z), 0 = empty, else 1..materials.size().
    /// Throws Error for z outside the range, a slice given twice or an index not in the table.
    void writeSlice(int32_t z, const uint8_t* material);
    /// Checks every slice came, writes the manifest / grid file, renames into place.
    void finish();

    const MaterialVolumeInfo& info() const;

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

/// Reads a material volume slice by slice (a slice stack or material.vdb, by isMaterialVdbPath).
/// The constructor validates the header (manifest / metadata) and throws InputError naming the
/// file and the problem; readSlice validates each slice (file present, size, 8-bit RGBA, every
/// colour in the table). readSlice is thread-safe for concurrent calls.
class MaterialSliceReader {
public:
    explicit MaterialSliceReader(const std::string& path);
    ~MaterialSliceReader();
    MaterialSliceReader(const MaterialSliceReader&) = delete;
    MaterialSliceReader& operator=(const MaterialSliceReader&) = delete;

    const MaterialVolumeInfo& info() const;
    /// The slices stored: [zBegin, zEnd) within [0, info().dims.z).
    int32_t zBegin() const;
    int32_t zEnd() const;
    /// Fills out[y * W + x] with the material index of voxel (x, y, z), z in [zBegin, zEnd).
    void readSlice(int32_t z, uint8_t* out) const;
    /// The command line recorded by the producer.
    const std::string& commandLine() const;

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

/// The file name of slice z in a material slice stack: "slice_000042.png".
std::string materialSliceFileName(int32_t z);

/// The materials table as stored in manifests and metadata: [{index, name, rgba}, …].
nlohmann::json materialsToJson(const std::vector<MaterialInfo>& materials);
/// Parses materialsToJson's form; throws InputError naming `where` on a malformed table.
std::vector<MaterialInfo> materialsFromJson(const nlohmann::json& j, const std::string& where);

} // namespace metamer
