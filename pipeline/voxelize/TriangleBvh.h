/// @file TriangleBvh.h
/// @brief Internal: a bounding-volume hierarchy over a mesh's triangles for box queries, and the
/// exact closest point on a triangle.
#pragma once

#include <metamer/io/Mesh.h>

#include <glm/common.hpp>
#include <glm/vec3.hpp>

#include <cstdint>
#include <vector>

namespace metamer {
namespace detail {

struct Box {
    glm::dvec3 lo{1e300}, hi{-1e300};
    void extend(const glm::dvec3& p) {
        lo = glm::min(lo, p);
        hi = glm::max(hi, p);
    }
    void extend(const Box& b) {
        lo = glm::min(lo, b.lo);
        hi = glm::max(hi, b.hi);
    }
    bool overlaps(const Box& b) const {
        return lo.x <= b.hi.x && b.lo.x <= hi.x && lo.y <= b.hi.y && b.lo.y <= hi.y &&
               lo.z <= b.hi.z && b.lo.z <= hi.z;
    }
};

class TriangleBvh {
public:
    explicit TriangleBvh(const MeshPart& mesh);
    /// Appends (ascending) the indices of triangles whose bounding box overlaps box.
    void query(const Box& box, std::vector<uint32_t>& out) const;

private:
    struct Node {
        Box box;
        uint32_t first, count; // leaf: triangles mOrder[first, first + count); inner: count = 0
        uint32_t left, right;
    };
    uint32_t build(uint32_t first, uint32_t count, std::vector<Box>& boxes,
                   std::vector<glm::dvec3>& centres);
    std::vector<Node> mNodes;
    std::vector<uint32_t> mOrder;
};

/// The point of triangle (a, b, c) closest to p, as barycentric weights (wa, wb, wc).
glm::dvec3 closestPointBarycentric(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b,
                                   const glm::dvec3& c);

} // namespace detail
} // namespace metamer
