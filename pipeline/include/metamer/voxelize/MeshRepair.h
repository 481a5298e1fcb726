/// @file MeshRepair.h
/// @brief Making a mesh fit for inside/outside classification before voxelization.
///
/// The voxelizer classifies voxel centres by the nonzero winding rule along z-columns, which is
/// exact for closed, consistently oriented meshes (non-manifold and self-intersecting included).
/// Real files are often not: faces flipped, whole shells inside out, small holes. This step:
///  1. drops degenerate triangles (repeated vertex index, zero area),
///  2. makes orientation consistent within each edge-connected component across manifold edges,
///  3. closes boundary loops (holes) with a fan of triangles around the loop's centroid,
///  4. turns each closed component outward (positive signed volume).
/// It reports what it did so the caller can tell the user; it never silently invents geometry
/// beyond the hole caps it reports.
#pragma once

#include <metamer/io/Mesh.h>

#include <cstddef>

namespace metamer {

struct MeshRepairReport {
    size_t degenerateTrianglesRemoved = 0;
    size_t trianglesFlipped = 0;      ///< flipped to agree with their component's orientation
    size_t componentsInverted = 0;    ///< whole components turned outward
    size_t components = 0;
    size_t boundaryEdges = 0;         ///< open edges found before closing holes
    size_t holesClosed = 0;
    size_t capTrianglesAdded = 0;
    /// After repair: every undirected edge is used equally often in both directions, so the
    /// nonzero winding rule is exact. False means the caller must use a more robust rule
    /// (even-odd) or refuse the mesh.
    bool closedAndOriented = false;
};

/// Repairs mesh in place (positions, triangles and every per-triangle attribute stay aligned;
/// cap triangles get the attributes of an adjacent boundary triangle).
MeshRepairReport repairForVoxelization(MeshPart& mesh);

} // namespace metamer
