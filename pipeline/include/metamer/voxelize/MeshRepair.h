/// @file MeshRepair.h
/// @brief Making a mesh fit for inside/outside classification before voxelization.
///
/// The voxelizer classifies voxel centres by the nonzero winding rule along z-columns, which is
/// exact for closed, consistently oriented meshes (non-manifold and self-intersecting included).
/// Real files are often not: faces flipped, whole shells inside out, small holes. This step:
///  0. welds vertices with exactly equal positions, for topology only (files split vertices at
///     UV and colour seams); the mesh keeps its own indices, so vertex attributes keep their
///     meaning,
///  1. drops degenerate triangles (repeated welded vertex, exactly zero cross product),
///  2. makes orientation consistent within each component connected through manifold edges
///     (edges of exactly two triangles; non-manifold edges are not crossed), keeping the
///     orientation most of the component's triangles already have,
///  3. closes boundary loops (holes) with a fan of triangles around the loop's centroid (one
///     triangle for a three-edge loop); loops are cut wherever they revisit a vertex, so two
///     holes touching at a vertex get separate caps. An open sheet becomes double-sided, of
///     zero volume,
///  4. turns each closed component outward (positive signed volume). A component that is open on
///     its own but closes together with others across non-manifold edges is turned as one with
///     them. Nested shells are each turned outward, so an inner shell that faced inward (a
///     cavity) becomes solid under the nonzero rule.
/// It reports what it did so the caller can tell the user; it never silently invents geometry
/// beyond the hole caps it reports. Deterministic (ties broken by triangle index), O(T log T)
/// time, O(T + V) memory.
#pragma once

#include <metamer/io/Mesh.h>

#include <cstddef>

namespace metamer {

/// What repairForVoxelization did.
struct MeshRepairReport {
    size_t degenerateTrianglesRemoved = 0;
    size_t trianglesFlipped = 0;   ///< flipped to agree with the majority of their component
    size_t componentsInverted = 0; ///< whole components turned outward
    size_t components = 0;         ///< after capping; those closing only together count as one
    size_t boundaryEdges = 0;      ///< open half-edges (with multiplicity), after step 2
    size_t holesClosed = 0;        ///< boundary loops capped
    size_t capTrianglesAdded = 0;
    /// After repair: every undirected edge is used equally often in both directions, so the
    /// nonzero winding rule is exact. False means the caller must use a more robust rule
    /// (even-odd) or refuse the mesh.
    bool closedAndOriented = false;
};

/// Repairs mesh in place. Positions, triangles and every per-triangle attribute stay aligned:
/// removed triangles take their attributes with them, a flip swaps corners 1 and 2 and their
/// texcoords. Each cap triangle copies the face colour, material and corner texcoords of the
/// triangle across its loop edge (the centroid corner gets the midpoint of that edge's
/// texcoords); a fan's centroid is appended to positions, with the mean of the loop's vertex
/// colours when the mesh has them.
/// @throw InputError if an index is out of range or an attribute array has the wrong length.
MeshRepairReport repairForVoxelization(MeshPart& mesh);

} // namespace metamer
