/// @file GcvfWriter.h
/// @brief Printer jobs for GrabCAD Voxel Print (Stratasys J750/J850 class PolyJet printers):
/// a folder of per-layer RGBA PNGs with ConfigFile.xml and manifest.json, or the same files
/// zipped as a `.gcvf` (docs/export.md).
///
/// Layers: one 8-bit RGBA PNG per printed layer (never palette), all the same size, at
/// dpiX × dpiY (default 600 × 300, i.e. 42.3 × 84.7 µm) and layerUm thick (27 or 14 µm),
/// named slice_<n>.png, n = 0, 1, … (no zero padding: ConfigFile.xml names them by
/// ImageFilePrefix + index). Pixel colour = the material's display RGBA, empty = the background
/// RGBA; ≤ 6 materials per layer; at least minSlices layers (empty layers are appended on top).
///
/// Orientation: layer 0 is the first printed (the build-plate side, the volume's z = 0); image
/// column c is +x (c = 0 at the volume's minimum x); image row 0 is the volume's *maximum* y, so
/// an image viewed normally is the print seen from above (+z) with +x right and +y up, not a
/// mirror image.
///
/// Resampling: where the input voxel size differs from the target pitch by more than
/// matchTolerance (relative), each axis is resampled by nearest neighbour: output index k takes
/// the input voxel containing the centre of output voxel k, i.e.
/// min(n − 1, floor((k + ½) · target / input)); the output has round(n · input / target) voxels
/// on that axis. Within the tolerance the voxels map 1:1 (the print scales by < tolerance).
#pragma once

#include <metamer/export/MaterialStack.h>
#include <metamer/halftone/Printer.h>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace metamer {

/// Where the written slices lie in a whole job, so that parts written apart (`metamer print
/// --slices`, docs/shards.md) hold exactly the job's layers and can be merged (GcvfMerge.h).
struct GcvfJobPart {
    int32_t inputSlices = 0;  ///< the whole job's input slices; 0: the volume is the whole job
    int32_t sliceBegin = 0;   ///< the volume's first slice within the job
    glm::dvec3 originMm{0.0}; ///< the whole job's origin (used when inputSlices > 0)
    /// Hash of the job's inputs and settings (print/JobIdentity.h), recorded with the part's
    /// range in manifest.json's "job" record; empty: no record (a job that cannot be merged).
    std::string identity;
};

struct GcvfOptions {
    bool zip = true;               ///< true: one .gcvf file; false: a folder with the same files
    int dpiX = 600;                ///< printer x resolution, dots per inch
    int dpiY = 300;                ///< printer y resolution, dots per inch
    double layerUm = 27.0;         ///< layer thickness, µm (J750: 27 high mix, 14 high quality)
    double matchTolerance = 0.005; ///< relative voxel-size difference taken as equal
    int32_t minSlices = 30;        ///< GrabCAD's minimum; shorter jobs get empty layers on top
    int maxMaterialsPerLayer = 6;  ///< GrabCAD's limit of colours per image
    std::array<uint8_t, 4> background{0, 0, 0, 0}; ///< RGBA of empty pixels
    int pngCompression = 1;  ///< 1: the fast run encoder (detail::IndexedPngEncoder,
                             ///< docs/export.md); 0, 2..9: that zlib level (smaller files
                             ///< for noisy layers, several times slower)
    std::string commandLine; ///< recorded in manifest.json
    /// The job these slices belong to. The writer plans the whole job's layers (resampling in
    /// z included) and writes those whose input slice is one of its own, under their job names
    /// slice_<k>.png; the part holding the job's last slice also writes the padding layers.
    /// ConfigFile.xml's SliceRange gives the part's first layer and count, manifest.json
    /// describes the whole job, with the part's voxel counts and its "job" record.
    GcvfJobPart job;
};

/// The job geometry a printer description gives: dpiX, dpiY = 25.4 / its voxel's x, y (mm),
/// rounded (the J750's 0.0423 × 0.0847 mm: 600 × 300; the J5's 0.0847 mm: 300 × 300), and the
/// layer thickness layerUm, which must be one of its layer modes (0: its first mode). The other
/// options keep their defaults.
/// @throw UsageError naming the printer and its modes if layerUm is none of them.
GcvfOptions gcvfOptionsFor(const Printer& printer, double layerUm = 0);

/// How a material volume maps onto printer layers (computed before any work).
struct GcvfPlan {
    glm::ivec3 inputDims{0};
    int32_t width = 0, height = 0; ///< layer image size, pixels
    int32_t modelLayers = 0;       ///< layers that carry the volume
    int32_t layers = 0;            ///< modelLayers + empty padding layers
    glm::dvec3 targetVoxel{0.0};   ///< mm: 25.4/dpiX, 25.4/dpiY, layerUm/1000
    glm::bvec3 resampled{false};   ///< per axis: nearest-neighbour resampling applied
    std::vector<int32_t> sourceX;  ///< per image column: input x
    std::vector<int32_t> sourceY;  ///< per image row: input y (row 0 = max y)
    std::vector<int32_t> sourceZ;  ///< per model layer: input z
};

/// Plans the export; throws UsageError for impossible options (dpi, layer, tolerance, more
/// than 6 materials' worth of colour collisions with the background, …).
GcvfPlan planGcvf(const MaterialVolumeInfo& info, const GcvfOptions& options);

/// Writes a GrabCAD Voxel Print job from material slices, streamed: writeSlice may be called
/// from several threads, for each input z in [0, info.dims.z) exactly once, in any order (the
/// print stage hands them in ascending z). Each slice is resampled, coloured and encoded to PNG
/// at once (in the calling thread). A .gcvf is written as a stream: each layer goes into the
/// archive (a temporary file beside the output; PNG entries stored, not deflated again) as
/// soon as the layers before it are in, so memory stays at a few layers whatever the job size
/// and each byte is written once; finish() adds ConfigFile.xml and manifest.json (their totals
/// are known only then, so they come last, in the bytes and in the central directory) and
/// renames the archive into place. The folder form writes each layer as a file into a
/// temporary folder that finish() renames. Nothing that looks complete exists before finish()
/// returns.
class GcvfWriter {
public:
    GcvfWriter(const std::string& path, const MaterialVolumeInfo& info, const GcvfOptions& options);
    ~GcvfWriter();
    GcvfWriter(const GcvfWriter&) = delete;
    GcvfWriter& operator=(const GcvfWriter&) = delete;

    /// Input slice z: material[y * W + x], 0 = empty. Throws InputError if a layer it makes
    /// would need more than maxMaterialsPerLayer colours, Error for a bad z or index.
    void writeSlice(int32_t z, const uint8_t* material);
    void finish();

    const GcvfPlan& plan() const;
    /// Voxels per material index (0 = empty) over all written layers, after resampling and
    /// repetition; complete after finish().
    const std::vector<uint64_t>& voxelCounts() const;

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

/// Exports a whole material volume (slice stack or material.vdb) in parallel over slices (TBB),
/// with a progress line. Throws InputError if the input lacks slices of its volume.
void exportGcvf(const MaterialSliceReader& input, const std::string& output,
                const GcvfOptions& options);

/// The name of layer n in a job: "slice_<n>.png".
std::string gcvfLayerFileName(int32_t n);

} // namespace metamer
