/// @file MeshSummary.h
/// @brief What a mesh file holds, before voxelizing: its bodies (parts), their triangles,
/// textures and colours (`metamer info MESH`).
#pragma once

#include <metamer/io/Mesh.h>

#include <string>
#include <vector>

namespace metamer {

/// One body of a mesh file.
struct MeshBodySummary {
    std::string name;
    size_t vertices = 0, triangles = 0;
    size_t texturedTriangles = 0;      ///< faces whose material has a texture
    std::vector<std::string> textures; ///< "material: image path" per texture used
    size_t distinctColors = 0; ///< distinct constant RGBA among materials, vertex and face colours
    bool translucent = false;  ///< some material, vertex or face colour has A < 1
    double bboxMin[3] = {0, 0, 0}, bboxMax[3] = {0, 0, 0}; ///< file units, transforms applied
};

/// The bodies of parts, in order.
std::vector<MeshBodySummary> summarizeMesh(const std::vector<MeshPart>& parts);

/// Human-readable text: one line per body and a total line, e.g.
///   "body 1 'Cube': 12 triangles, 8 vertices, 1 texture (12 textured), 3 colours, ..."
std::string formatMeshSummary(const std::string& path, const std::vector<MeshBodySummary>& bodies);

} // namespace metamer
