/// @file GcvfReader.h
/// @brief Reading a GrabCAD Voxel Print job (a `.gcvf` zip or a job folder, GcvfWriter.h) back
/// into material indices, layer by layer, for tools that look at a finished job (the soft
/// proof, proof/Proof.h).
///
/// The job's geometry comes from its manifest.json (metamer's record) when there is one, else
/// from ConfigFile.xml (what GrabCAD reads): the layer size, dpi and layer thickness give the
/// voxel size (25.4 / dpiX, 25.4 / dpiY mm, thickness / 10⁶ mm). The material table is the
/// manifest's (names and display RGBA, in index order) or else ConfigFile.xml's MaterialList;
/// a pixel whose RGBA is the background is empty, any other colour must be one of the table's.
///
/// Orientation is undone: layer k is volume z = k, image column c is x = c, image row r is
/// y = height − 1 − r (row 0 is the job's maximum y). With a manifest, the empty padding layers
/// that the writer appends on top (manifest "padding_slices") are not part of the volume, so a
/// job exported 1:1 from a material volume reads back as that volume.
///
/// Memory: the constructor reads the two small text files and the zip's central directory;
/// each readLayer decodes one layer PNG (its compressed bytes and its RGBA), nothing is cached.
#pragma once

#include <metamer/export/MaterialStack.h>

#include <array>
#include <cstdint>
#include <memory>
#include <string>

namespace metamer {

/// True if path looks like a job: a file ending in ".gcvf", or a folder holding ConfigFile.xml.
bool isGcvfJobPath(const std::string& path);

class GcvfReader {
public:
    /// Opens the job; throws InputError naming path and the problem: missing, not a zip (or a
    /// truncated one: no central directory), no ConfigFile.xml and no manifest.json, a
    /// manifest or ConfigFile.xml without the fields above, an empty material table.
    explicit GcvfReader(const std::string& path);
    ~GcvfReader();
    GcvfReader(const GcvfReader&) = delete;
    GcvfReader& operator=(const GcvfReader&) = delete;

    /// dims = (layer width, layer height, model layers); voxelSize from dpi and thickness;
    /// originMm from the manifest (else 0); materials as above; metadata = the manifest's
    /// input.metadata (the producer's record, e.g. its printer), else an empty object.
    const MaterialVolumeInfo& info() const;
    /// Layers in the job, padding included.
    int32_t layerCount() const;
    /// The display RGBA of empty pixels.
    const std::array<uint8_t, 4>& background() const;

    /// Fills out[y · W + x] with the material index of voxel (x, y, z), z in [0, dims.z):
    /// 0 = empty, i + 1 = materials[i]. Throws InputError naming the job and the layer if the
    /// layer is missing, damaged (its CRC), not an 8-bit RGBA PNG of the job's size, or holds a
    /// colour that is neither the background nor a material of the table. Thread-safe.
    void readLayer(int32_t z, uint8_t* out) const;

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

} // namespace metamer
