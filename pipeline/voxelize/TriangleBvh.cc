#include "TriangleBvh.h"

#include <glm/geometric.hpp>

#include <algorithm>
#include <numeric>

namespace metamer {
namespace detail {

TriangleBvh::TriangleBvh(const MeshPart& mesh) {
    const size_t n = mesh.triangles.size();
    std::vector<Box> boxes(n);
    std::vector<glm::dvec3> centres(n);
    for (size_t f = 0; f < n; ++f) {
        for (int k = 0; k < 3; ++k)
            boxes[f].extend(mesh.positions[mesh.triangles[f][k]]);
        centres[f] = 0.5 * (boxes[f].lo + boxes[f].hi);
    }
    mOrder.resize(n);
    std::iota(mOrder.begin(), mOrder.end(), 0u);
    mNodes.reserve(2 * n / 4 + 1);
    if (n) build(0, uint32_t(n), boxes, centres);
}

uint32_t TriangleBvh::build(uint32_t first, uint32_t count, std::vector<Box>& boxes,
                            std::vector<glm::dvec3>& centres) {
    const uint32_t index = uint32_t(mNodes.size());
    mNodes.push_back({});
    Box box, centreBox;
    for (uint32_t k = first; k < first + count; ++k) {
        box.extend(boxes[mOrder[k]]);
        centreBox.extend(centres[mOrder[k]]);
    }
    if (count <= 4) {
        mNodes[index] = {box, first, count, 0, 0};
        return index;
    }
    const glm::dvec3 extent = centreBox.hi - centreBox.lo;
    const int axis =
        extent.x >= extent.y && extent.x >= extent.z ? 0 : (extent.y >= extent.z ? 1 : 2);
    const uint32_t mid = first + count / 2;
    // Median split with the triangle index as tie-break: the tree, and so every query's result
    // order, is deterministic.
    std::nth_element(mOrder.begin() + first, mOrder.begin() + mid, mOrder.begin() + first + count,
                     [&](uint32_t a, uint32_t b) {
                         return centres[a][axis] < centres[b][axis] ||
                                (centres[a][axis] == centres[b][axis] && a < b);
                     });
    const uint32_t left = build(first, mid - first, boxes, centres);
    const uint32_t right = build(mid, first + count - mid, boxes, centres);
    mNodes[index] = {box, first, 0, left, right};
    return index;
}

void TriangleBvh::query(const Box& box, std::vector<uint32_t>& out) const {
    const size_t start = out.size();
    if (mNodes.empty()) return;
    uint32_t stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top) {
        const Node& node = mNodes[stack[--top]];
        if (!node.box.overlaps(box)) continue;
        if (node.count) {
            for (uint32_t k = node.first; k < node.first + node.count; ++k)
                out.push_back(mOrder[k]);
        } else {
            stack[top++] = node.left;
            stack[top++] = node.right;
        }
    }
    std::sort(out.begin() + long(start), out.end());
}

glm::dvec3 closestPointBarycentric(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b,
                                   const glm::dvec3& c) {
    // Voronoi regions of the triangle's vertices, edges and face, tested in turn.
    const glm::dvec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
    const glm::dvec3 bp = p - b;
    const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        const double v = d1 / (d1 - d3);
        return {1 - v, v, 0};
    }
    const glm::dvec3 cp = p - c;
    const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) {
        const double w = d2 / (d2 - d6);
        return {1 - w, 0, w};
    }
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
        const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return {0, 1 - w, w};
    }
    const double denom = va + vb + vc;
    if (!(denom > 0)) return {1, 0, 0}; // degenerate triangle: fall back to a vertex
    const double v = vb / denom, w = vc / denom;
    return {1 - v - w, v, w};
}

} // namespace detail
} // namespace metamer
