/// @file SceneObjects.h
/// @brief From a Scene (file or mesh list) to the objects the voxelizer takes: meshes read,
/// scaled to millimetres, split into parts, colour overrides and shaders attached.
#pragma once

#include <metamer/io/MeshReader.h>
#include <metamer/io/Scene.h>
#include <metamer/voxelize/Voxelize.h>

#include <optional>
#include <vector>

namespace metamer {

/// What the command line says on top of the scene file (command-line values win).
struct SceneOverrides {
    std::optional<glm::dvec3> voxel; ///< mm
    std::optional<double> scale;     ///< mesh units → mm
    std::optional<double> size;      ///< longest side of the print, mm
    MeshReadOptions read;
};

struct LoadedScene {
    std::vector<VoxelizeObject> objects;
    glm::dvec3 voxel{kJ750VoxelMm[0], kJ750VoxelMm[1], kJ750VoxelMm[2]};
    /// Scene units → mm: mm = scale · (placed scene-unit position) + offset, where a scene unit
    /// is an OBJ/PLY/OFF/STL unit (glTF: a millimetre, 1/1000 of its metre) after the object's
    /// transform. `size` sets both (it fits the bounding box, keeping its low corner).
    double scale = 1.0;
    glm::dvec3 offset{0.0};
    std::vector<std::string> inputs; ///< every mesh file read, once each, in scene order
    size_t meshReads = 0;            ///< readMesh() calls: one per distinct file
};

/// Applies an affine map to a part's positions; a mirroring one (negative determinant) also
/// reverses each triangle's corners (and their texture coordinates), so triangles stay
/// counter-clockwise seen from outside.
void transformMesh(MeshPart& part, const glm::dmat4& matrix);

/// Reads every mesh of the scene. Units: OBJ/PLY/OFF/STL coordinates are taken as mm and glTF
/// as metres (its specification), both times `scale` (default 1); `size` instead scales the
/// whole print so its longest side is that many mm. With read.splitParts each part of a file
/// (a glTF mesh instance) is its own object named "object/part"; all parts share the scene
/// object's priority, so by the default tie-break nested parts win over the shells around them.
/// An object's `transform` applies in scene units, before `scale` and `size`. Each distinct
/// mesh file (by its canonical path; the read options are the same for the whole scene) is
/// read once however many objects place it; every object gets its own copy of the parts.
LoadedScene loadScene(const Scene& scene, const SceneOverrides& overrides);

} // namespace metamer
