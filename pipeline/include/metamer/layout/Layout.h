/// @file Layout.h
/// @brief Packing parts and whole scenes onto the build plate (`metamer layout`, docs/layout.md).
///
/// Each input (a scene, or a mesh as a one-object scene) is one rigid group: it is loaded as it
/// would print alone (its own `scale`/`size`, glTF in metres), its objects keep their relative
/// positions and priorities, and its footprint is the x/y bounding box of every placed vertex.
/// The copies of all inputs are packed onto the plate by a deterministic shelf rule
/// (packFootprints) with a gap between footprints, each standing on z = 0. The result is a scene
/// with one object per placed scene object, its `transform` taking the mesh from its own units
/// straight to plate millimetres, and neither `scale` nor `size`, so it prints at real size.
/// Objects with a shader get a `shader_box`: their copy's bounding box, so that position-based
/// shaders (plane-cut, gradient) cut and fade each copy as they did the scene alone.
#pragma once

#include <metamer/io/MeshReader.h>
#include <metamer/io/Scene.h>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <optional>
#include <string>
#include <vector>

namespace metamer {

struct LayoutSettings {
    double plateWidth = 490.0;         ///< mm along x (a J750 tray: 490 × 390 × 200 mm)
    double plateDepth = 390.0;         ///< mm along y
    std::optional<double> plateHeight; ///< mm along z: when given, taller groups are refused
    double gap = 5.0;                  ///< mm between footprints (not at the plate's edges)
    int copies = 1;                    ///< copies of each input
    MeshReadOptions read;              ///< how meshes are read (only their geometry is used)
};

/// One placed copy of one input.
struct LayoutItem {
    size_t input = 0;            ///< index into the inputs
    int copy = 1;                ///< 1-based
    glm::dvec3 lo{0.0}, hi{0.0}; ///< its bounding box as placed, mm (lo.z = 0)
};

struct LayoutResult {
    /// The tray: mesh paths as the inputs give them (write it with sceneJson()); voxel from the
    /// inputs when they give one; no scale, no size.
    Scene tray;
    std::vector<LayoutItem> items;   ///< input-major: every copy of input 0, then of input 1, …
    glm::dvec2 used{0.0};            ///< the packing's extent from the plate's corner, mm
    std::vector<std::string> inputs; ///< every file read: each scene file, then its meshes
};

/// Shelf packing of w × d footprints (mm) on a W × D plate with `gap` between footprints:
/// items are taken by decreasing depth (then decreasing width, then index); each goes on the
/// first shelf, bottom to top, whose row still has room for it along x, else on a new shelf
/// above the last (the last shelf's depth + gap higher) if that fits in D; else it stays off
/// the plate. Returns each item's low corner, or nothing for the items that did not fit.
std::vector<std::optional<glm::dvec2>> packFootprints(const std::vector<glm::dvec2>& sizes,
                                                      double plateWidth, double plateDepth,
                                                      double gap);

/// Loads every input, packs settings.copies copies of each, and builds the tray. Throws
/// InputError when a group is larger than the plate, when not all copies fit (saying how many
/// did), or when the inputs give different voxel sizes; UsageError for a bad plate, gap or
/// copy count.
LayoutResult layoutScenes(const std::vector<Scene>& inputs, const LayoutSettings& settings);

} // namespace metamer
