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
    double scale = 1.0;              ///< the factor applied to OBJ/PLY/OFF/STL units
    std::vector<std::string> inputs; ///< every mesh file read
};

/// Reads every mesh of the scene. Units: OBJ/PLY/OFF/STL coordinates are taken as mm and glTF
/// as metres (its specification), both times `scale` (default 1); `size` instead scales the
/// whole print so its longest side is that many mm. With read.splitParts each part of a file
/// (a glTF mesh instance) is its own object named "object/part"; all parts share the scene
/// object's priority, so by the default tie-break nested parts win over the shells around them.
LoadedScene loadScene(const Scene& scene, const SceneOverrides& overrides);

} // namespace metamer
