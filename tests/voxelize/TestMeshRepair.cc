#include <metamer/voxelize/MeshRepair.h>

#include <metamer/core/Error.h>

#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

using namespace metamer;

namespace {

/// An axis-aligned box, 8 vertices (index = x + 2y + 4z bits), 12 triangles, CCW outward.
MeshPart makeBox(const glm::dvec3& lo, const glm::dvec3& hi) {
    MeshPart m;
    for (int i = 0; i < 8; ++i)
        m.positions.push_back({i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z});
    const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                             {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) {
        m.triangles.push_back(glm::uvec3(q[0], q[1], q[2]));
        m.triangles.push_back(glm::uvec3(q[0], q[2], q[3]));
    }
    return m;
}

MeshPart makeUnitCube() {
    return makeBox(glm::dvec3(0.0), glm::dvec3(1.0));
}

/// Appends b to a (indices shifted; no attributes).
void append(MeshPart& a, const MeshPart& b) {
    const uint32_t base = uint32_t(a.positions.size());
    a.positions.insert(a.positions.end(), b.positions.begin(), b.positions.end());
    for (const glm::uvec3& t : b.triangles)
        a.triangles.push_back(t + glm::uvec3(base));
}

void flipTriangle(MeshPart& m, size_t t) {
    std::swap(m.triangles[t].y, m.triangles[t].z);
}

/// Signed volume, computed independently of the implementation (about the origin).
double signedVolume(const MeshPart& m) {
    double v = 0;
    for (const glm::uvec3& t : m.triangles)
        v += glm::dot(m.positions[t.x], glm::cross(m.positions[t.y], m.positions[t.z]));
    return v / 6.0;
}

/// Generalized winding number at p (sum of signed solid angles / 4π, Van Oosterom–Strackee):
/// the inside/outside answer the voxelizer's nonzero rule must reproduce.
double windingNumber(const MeshPart& m, const glm::dvec3& p) {
    double sum = 0;
    for (const glm::uvec3& t : m.triangles) {
        const glm::dvec3 a = m.positions[t.x] - p, b = m.positions[t.y] - p,
                         c = m.positions[t.z] - p;
        const double la = glm::length(a), lb = glm::length(b), lc = glm::length(c);
        const double det = glm::dot(a, glm::cross(b, c));
        const double den =
            la * lb * lc + glm::dot(a, b) * lc + glm::dot(a, c) * lb + glm::dot(b, c) * la;
        sum += 2.0 * std::atan2(det, den);
    }
    return sum / (4.0 * M_PI);
}

/// Brute-force check on positions (not indices): every undirected edge used equally often in
/// both directions.
bool balancedByPosition(const MeshPart& m) {
    using Point = std::array<double, 3>;
    std::map<std::pair<Point, Point>, int> net;
    for (const glm::uvec3& t : m.triangles)
        for (int k = 0; k < 3; ++k) {
            const glm::dvec3 a = m.positions[t[k]], b = m.positions[t[(k + 1) % 3]];
            const Point pa{a.x, a.y, a.z}, pb{b.x, b.y, b.z};
            if (pa < pb)
                ++net[{pa, pb}];
            else
                --net[{pb, pa}];
        }
    for (const auto& e : net)
        if (e.second != 0) return false;
    return true;
}

std::array<uint32_t, 3> sortedCorners(const glm::uvec3& t) {
    std::array<uint32_t, 3> s{t.x, t.y, t.z};
    std::sort(s.begin(), s.end());
    return s;
}

/// True when b is a, or a with its winding kept (a rotation of the same cycle).
bool sameCycle(const glm::uvec3& a, const glm::uvec3& b) {
    for (int r = 0; r < 3; ++r)
        if (a.x == b[r] && a.y == b[(r + 1) % 3] && a.z == b[(r + 2) % 3]) return true;
    return false;
}

} // namespace

TEST(MeshRepair, ClosedOutwardCubeIsLeftAlone) {
    MeshPart m = makeUnitCube();
    const MeshPart before = m;
    const MeshRepairReport r = repairForVoxelization(m);
    EXPECT_TRUE(r.closedAndOriented);
    EXPECT_EQ(r.degenerateTrianglesRemoved, 0u);
    EXPECT_EQ(r.trianglesFlipped, 0u);
    EXPECT_EQ(r.componentsInverted, 0u);
    EXPECT_EQ(r.components, 1u);
    EXPECT_EQ(r.boundaryEdges, 0u);
    EXPECT_EQ(r.holesClosed, 0u);
    EXPECT_EQ(m.positions, before.positions);
    EXPECT_EQ(m.triangles, before.triangles);
}

TEST(MeshRepair, RandomlyFlippedFacesAreTurnedBack) {
    // Every number of flipped triangles but the tie (6 of 12): the minority is flipped to agree
    // with the majority, and when the majority was the flipped side the cube is then inverted.
    std::mt19937 rng(/*seed=*/12345);
    for (int flipped = 0; flipped <= 12; ++flipped) {
        if (flipped == 6) continue;
        for (int trial = 0; trial < 5; ++trial) {
            MeshPart m = makeUnitCube();
            const MeshPart original = m;
            std::vector<size_t> order(12);
            for (size_t i = 0; i < 12; ++i)
                order[i] = i;
            std::shuffle(order.begin(), order.end(), rng);
            for (int i = 0; i < flipped; ++i)
                flipTriangle(m, order[i]);
            const MeshRepairReport r = repairForVoxelization(m);
            SCOPED_TRACE("flipped " + std::to_string(flipped));
            EXPECT_TRUE(r.closedAndOriented);
            EXPECT_EQ(r.trianglesFlipped, size_t(std::min(flipped, 12 - flipped)));
            EXPECT_EQ(r.componentsInverted, flipped > 6 ? 1u : 0u);
            EXPECT_EQ(r.capTrianglesAdded, 0u);
            EXPECT_NEAR(signedVolume(m), 1.0, 1e-15);
            ASSERT_EQ(m.triangles.size(), 12u);
            for (size_t t = 0; t < 12; ++t)
                EXPECT_TRUE(sameCycle(original.triangles[t], m.triangles[t]));
        }
    }
}

TEST(MeshRepair, InsideOutCubeIsInverted) {
    MeshPart m = makeUnitCube();
    for (size_t t = 0; t < m.triangles.size(); ++t)
        flipTriangle(m, t);
    ASSERT_NEAR(signedVolume(m), -1.0, 1e-15);
    const MeshRepairReport r = repairForVoxelization(m);
    EXPECT_TRUE(r.closedAndOriented);
    EXPECT_EQ(r.trianglesFlipped, 0u);
    EXPECT_EQ(r.componentsInverted, 1u);
    EXPECT_NEAR(signedVolume(m), 1.0, 1e-15);
    EXPECT_NEAR(windingNumber(m, glm::dvec3(0.3, 0.6, 0.5)), 1.0, 1e-9);
}

TEST(MeshRepair, NestedCubesAreBothTurnedOutward) {
    MeshPart m = makeBox(glm::dvec3(0.0), glm::dvec3(3.0));
    MeshPart inner = makeBox(glm::dvec3(1.0), glm::dvec3(2.0));
    for (size_t t = 0; t < inner.triangles.size(); ++t)
        flipTriangle(inner, t);
    append(m, inner);
    const MeshRepairReport r = repairForVoxelization(m);
    EXPECT_TRUE(r.closedAndOriented);
    EXPECT_EQ(r.components, 2u);
    EXPECT_EQ(r.componentsInverted, 1u);
    EXPECT_NEAR(signedVolume(m), 27.0 + 1.0, 1e-12);
    EXPECT_NEAR(windingNumber(m, glm::dvec3(1.5)), 2.0, 1e-9);
    EXPECT_NEAR(windingNumber(m, glm::dvec3(0.5)), 1.0, 1e-9);
    EXPECT_NEAR(windingNumber(m, glm::dvec3(3.5)), 0.0, 1e-9);
}

TEST(MeshRepair, MissingFaceIsCappedWithAFan) {
    MeshPart m = makeUnitCube();
    for (size_t t = 0; t < m.triangles.size(); ++t)
        m.faceColors.push_back(glm::vec4(float(t), 0.0f, 0.0f, 1.0f));
    const MeshPart original = m;
    // Remove the +z face (triangles 2, 3).
    m.triangles.erase(m.triangles.begin() + 2, m.triangles.begin() + 4);
    m.faceColors.erase(m.faceColors.begin() + 2, m.faceColors.begin() + 4);
    const MeshRepairReport r = repairForVoxelization(m);
    EXPECT_EQ(r.boundaryEdges, 4u);
    EXPECT_EQ(r.holesClosed, 1u);
    EXPECT_EQ(r.capTrianglesAdded, 4u);
    EXPECT_TRUE(r.closedAndOriented);
    EXPECT_TRUE(balancedByPosition(m));
    EXPECT_NEAR(signedVolume(m), 1.0, 1e-12);
    ASSERT_EQ(m.positions.size(), 9u);
    EXPECT_EQ(m.positions[8], glm::dvec3(0.5, 0.5, 1.0));
    ASSERT_EQ(m.triangles.size(), 14u);
    ASSERT_EQ(m.faceColors.size(), 14u);
    // Each cap copies the colour of the triangle across its loop edge.
    for (size_t t = 10; t < 14; ++t) {
        const glm::uvec3 cap = m.triangles[t];
        ASSERT_EQ(cap.x, 8u);
        const size_t owner = size_t(m.faceColors[t].r);
        const auto corners = sortedCorners(original.triangles[owner]);
        EXPECT_TRUE(std::binary_search(corners.begin(), corners.end(), cap.y));
        EXPECT_TRUE(std::binary_search(corners.begin(), corners.end(), cap.z));
    }
}

TEST(MeshRepair, TwoSeparateHolesAreBothClosed) {
    MeshPart m = makeUnitCube();
    // Remove the -z face (0, 1) and the +z face (2, 3).
    m.triangles.erase(m.triangles.begin(), m.triangles.begin() + 4);
    const MeshRepairReport r = repairForVoxelization(m);
    EXPECT_EQ(r.boundaryEdges, 8u);
    EXPECT_EQ(r.holesClosed, 2u);
    EXPECT_EQ(r.capTrianglesAdded, 8u);
    EXPECT_TRUE(r.closedAndOriented);
    EXPECT_TRUE(balancedByPosition(m));
    EXPECT_NEAR(signedVolume(m), 1.0, 1e-12);
    ASSERT_EQ(m.positions.size(), 10u);
    std::set<std::array<double, 3>> centres;
    for (size_t v = 8; v < 10; ++v)
        centres.insert({m.positions[v].x, m.positions[v].y, m.positions[v].z});
    EXPECT_EQ(centres, (std::set<std::array<double, 3>>{{0.5, 0.5, 0.0}, {0.5, 0.5, 1.0}}));
}

TEST(MeshRepair, TriangularHoleGetsOneTriangleAndNoNewVertex) {
    MeshPart m = makeUnitCube();
    const glm::uvec3 removed = m.triangles[7];
    m.triangles.erase(m.triangles.begin() + 7);
    const MeshRepairReport r = repairForVoxelization(m);
    EXPECT_EQ(r.holesClosed, 1u);
    EXPECT_EQ(r.capTrianglesAdded, 1u);
    EXPECT_EQ(m.positions.size(), 8u);
    ASSERT_EQ(m.triangles.size(), 12u);
    EXPECT_TRUE(sameCycle(removed, m.triangles.back()));
    EXPECT_TRUE(r.closedAndOriented);
    EXPECT_NEAR(signedVolume(m), 1.0, 1e-15);
}

TEST(MeshRepair, HolesTouchingAtAVertexBecomeTwoLoops) {
    // Two removed triangles that share exactly one vertex leave a figure-eight boundary; it
    // must be capped as two triangles, restoring the cube without a fan. Every such pair of the
    // cube, so the walk starts both at and away from the shared vertex.
    const MeshPart cube = makeUnitCube();
    int pairs = 0;
    for (size_t a = 0; a < 12; ++a)
        for (size_t b = a + 1; b < 12; ++b) {
            const auto ca = sortedCorners(cube.triangles[a]), cb = sortedCorners(cube.triangles[b]);
            std::vector<uint32_t> common;
            std::set_intersection(ca.begin(), ca.end(), cb.begin(), cb.end(),
                                  std::back_inserter(common));
            if (common.size() != 1) continue;
            ++pairs;
            MeshPart m = cube;
            m.triangles.erase(m.triangles.begin() + b);
            m.triangles.erase(m.triangles.begin() + a);
            const MeshRepairReport r = repairForVoxelization(m);
            SCOPED_TRACE("removed " + std::to_string(a) + " and " + std::to_string(b));
            EXPECT_EQ(r.boundaryEdges, 6u);
            EXPECT_EQ(r.holesClosed, 2u);
            EXPECT_EQ(r.capTrianglesAdded, 2u);
            EXPECT_EQ(m.positions.size(), 8u);
            EXPECT_TRUE(r.closedAndOriented);
            EXPECT_NEAR(signedVolume(m), 1.0, 1e-15);
        }
    EXPECT_GT(pairs, 0);
}

TEST(MeshRepair, OpenTriangleBecomesDoubleSided) {
    MeshPart m;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    m.triangles = {{0, 1, 2}};
    const MeshRepairReport r = repairForVoxelization(m);
    EXPECT_EQ(r.boundaryEdges, 3u);
    EXPECT_EQ(r.holesClosed, 1u);
    EXPECT_EQ(r.capTrianglesAdded, 1u);
    EXPECT_TRUE(r.closedAndOriented);
    ASSERT_EQ(m.triangles.size(), 2u);
    EXPECT_TRUE(sameCycle(glm::uvec3(0, 2, 1), m.triangles[1]));
    EXPECT_EQ(signedVolume(m), 0.0);
    EXPECT_NEAR(windingNumber(m, glm::dvec3(0.2, 0.2, 0.1)), 0.0, 1e-12);
}

TEST(MeshRepair, FlatQuadBecomesDoubleSidedWithZeroVolume) {
    MeshPart m;
    m.positions = {{0, 0, 2}, {2, 0, 2}, {2, 1, 2}, {0, 1, 2}};
    m.triangles = {{0, 1, 2}, {0, 2, 3}};
    const MeshRepairReport r = repairForVoxelization(m);
    EXPECT_EQ(r.boundaryEdges, 4u);
    EXPECT_EQ(r.holesClosed, 1u);
    EXPECT_EQ(r.capTrianglesAdded, 4u);
    EXPECT_EQ(r.componentsInverted, 0u);
    EXPECT_TRUE(r.closedAndOriented);
    EXPECT_TRUE(balancedByPosition(m));
    ASSERT_EQ(m.positions.size(), 5u);
    EXPECT_EQ(m.positions[4], glm::dvec3(1.0, 0.5, 2.0));
    EXPECT_NEAR(signedVolume(m), 0.0, 1e-15);
    EXPECT_NEAR(windingNumber(m, glm::dvec3(0.5, 0.5, 1.9)), 0.0, 1e-12);
}

TEST(MeshRepair, DegenerateTrianglesGoAndAttributesFollowTheirTriangles) {
    // Each triangle carries its identity in every attribute: face colour r = id, material = id,
    // corner texcoord = (id, vertex index). After removals and flips each surviving triangle
    // must still carry its own values, with each texcoord at the corner of its vertex.
    MeshPart m = makeUnitCube();
    m.positions.push_back({0.5, 0.0, 0.0}); // 8: on edge 0-1
    m.positions.push_back(m.positions[3]);  // 9: a copy of vertex 3 (welds to it)
    std::vector<glm::uvec3> tris;
    std::vector<bool> degenerate;
    for (size_t t = 0; t < 12; ++t) {
        tris.push_back(m.triangles[t]);
        degenerate.push_back(false);
        if (t == 1) {
            tris.push_back({0, 0, 5});
            degenerate.push_back(true);
        } // repeated index
        if (t == 5) {
            tris.push_back({0, 8, 1});
            degenerate.push_back(true);
        } // zero area
        if (t == 9) {
            tris.push_back({3, 5, 9});
            degenerate.push_back(true);
        } // repeated weld
    }
    m.triangles = tris;
    const std::vector<size_t> toFlip = {0, 6, 11}; // indices into the new triangle list
    for (const size_t t : toFlip)
        flipTriangle(m, t);
    const size_t n = m.triangles.size();
    for (size_t t = 0; t < n; ++t) {
        m.faceColors.push_back(glm::vec4(float(t), 0.5f, 0.25f, 1.0f));
        m.faceMaterial.push_back(int32_t(t));
        for (int k = 0; k < 3; ++k)
            m.cornerTexcoords.push_back(glm::vec2(float(t), float(m.triangles[t][k])));
    }
    const MeshPart before = m;

    const MeshRepairReport r = repairForVoxelization(m);
    EXPECT_EQ(r.degenerateTrianglesRemoved, 3u);
    EXPECT_EQ(r.trianglesFlipped, toFlip.size());
    EXPECT_EQ(r.capTrianglesAdded, 0u);
    EXPECT_TRUE(r.closedAndOriented);
    EXPECT_NEAR(signedVolume(m), 1.0, 1e-15);
    ASSERT_EQ(m.triangles.size(), 12u);
    ASSERT_EQ(m.faceColors.size(), 12u);
    ASSERT_EQ(m.faceMaterial.size(), 12u);
    ASSERT_EQ(m.cornerTexcoords.size(), 36u);
    std::set<size_t> seen;
    size_t previous = 0;
    for (size_t t = 0; t < 12; ++t) {
        const size_t id = size_t(m.faceColors[t].r);
        ASSERT_LT(id, n);
        EXPECT_FALSE(degenerate[id]);
        if (t > 0) {
            EXPECT_GT(id, previous); // survivors keep their order
        }
        previous = id;
        seen.insert(id);
        EXPECT_EQ(m.faceColors[t], before.faceColors[id]);
        EXPECT_EQ(m.faceMaterial[t], int32_t(id));
        EXPECT_EQ(sortedCorners(m.triangles[t]), sortedCorners(before.triangles[id]));
        for (int k = 0; k < 3; ++k)
            EXPECT_EQ(m.cornerTexcoords[3 * t + k], glm::vec2(float(id), float(m.triangles[t][k])));
        const bool wasFlipped = std::find(toFlip.begin(), toFlip.end(), id) != toFlip.end();
        EXPECT_EQ(sameCycle(before.triangles[id], m.triangles[t]), !wasFlipped);
    }
    EXPECT_EQ(seen.size(), 12u);
}

TEST(MeshRepair, TwoCubesSharingAnEdgeStayClosedAndAreOrientedSeparately) {
    // The shared edge (1,1,z) is used by four triangles: orientation must not leak across it.
    MeshPart m = makeUnitCube();
    MeshPart b = makeBox(glm::dvec3(1.0, 1.0, 0.0), glm::dvec3(2.0, 2.0, 1.0));
    for (size_t t = 0; t < b.triangles.size(); ++t)
        flipTriangle(b, t); // b inside out
    flipTriangle(m, 4);     // one face of a flipped
    append(m, b);
    const MeshRepairReport r = repairForVoxelization(m);
    EXPECT_TRUE(r.closedAndOriented);
    EXPECT_TRUE(balancedByPosition(m));
    EXPECT_EQ(r.components, 2u);
    EXPECT_EQ(r.trianglesFlipped, 1u);
    EXPECT_EQ(r.componentsInverted, 1u);
    EXPECT_EQ(r.capTrianglesAdded, 0u);
    EXPECT_NEAR(signedVolume(m), 2.0, 1e-15);
    EXPECT_NEAR(windingNumber(m, glm::dvec3(0.5, 0.5, 0.5)), 1.0, 1e-9);
    EXPECT_NEAR(windingNumber(m, glm::dvec3(1.5, 1.5, 0.5)), 1.0, 1e-9);
    EXPECT_NEAR(windingNumber(m, glm::dvec3(1.5, 0.5, 0.5)), 0.0, 1e-9);
}

TEST(MeshRepair, SeamSplitVerticesAreWeldedForTopologyOnly) {
    // Each face has its own four vertices (as at UV seams): index-wise every edge is open.
    const MeshPart cube = makeUnitCube();
    MeshPart m;
    for (const glm::uvec3& t : cube.triangles) {
        const uint32_t base = uint32_t(m.positions.size());
        for (int k = 0; k < 3; ++k)
            m.positions.push_back(cube.positions[t[k]]);
        m.triangles.push_back({base, base + 1, base + 2});
    }
    flipTriangle(m, 3);
    flipTriangle(m, 8);
    const MeshPart before = m;
    const MeshRepairReport r = repairForVoxelization(m);
    EXPECT_EQ(r.boundaryEdges, 0u);
    EXPECT_EQ(r.holesClosed, 0u);
    EXPECT_EQ(r.trianglesFlipped, 2u);
    EXPECT_TRUE(r.closedAndOriented);
    EXPECT_EQ(m.positions, before.positions); // no vertex merged or moved
    for (size_t t = 0; t < m.triangles.size(); ++t)
        EXPECT_EQ(sortedCorners(m.triangles[t]), sortedCorners(before.triangles[t]));
    EXPECT_NEAR(signedVolume(m), 1.0, 1e-15);
}

TEST(MeshRepair, CapsUseTheOwnersVertexAndAverageVertexColours) {
    MeshPart m = makeUnitCube();
    for (size_t v = 0; v < 8; ++v)
        m.vertexColors.push_back(glm::vec4(float(v) / 8.0f, 0, 0, 1));
    m.triangles.erase(m.triangles.begin() + 2, m.triangles.begin() + 4); // +z face: 4 5 7 6
    const MeshRepairReport r = repairForVoxelization(m);
    ASSERT_EQ(r.holesClosed, 1u);
    ASSERT_EQ(m.vertexColors.size(), m.positions.size());
    EXPECT_FLOAT_EQ(m.vertexColors[8].r, (4 + 5 + 7 + 6) / 4.0f / 8.0f);
}

TEST(MeshRepair, RepairIsIdempotent) {
    MeshPart m = makeUnitCube();
    m.triangles.erase(m.triangles.begin() + 5);
    flipTriangle(m, 0);
    repairForVoxelization(m);
    const MeshPart once = m;
    const MeshRepairReport r = repairForVoxelization(m);
    EXPECT_EQ(r.trianglesFlipped + r.componentsInverted + r.boundaryEdges +
                  r.degenerateTrianglesRemoved,
              0u);
    EXPECT_TRUE(r.closedAndOriented);
    EXPECT_EQ(m.triangles, once.triangles);
    EXPECT_EQ(m.positions, once.positions);
}

TEST(MeshRepair, RejectsBrokenInput) {
    MeshPart m = makeUnitCube();
    m.sourceFile = "box.obj";
    m.triangles[3].y = 8;
    try {
        repairForVoxelization(m);
        FAIL() << "expected InputError";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("box.obj"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("triangle 3"), std::string::npos) << e.what();
    }
    MeshPart c = makeUnitCube();
    c.faceColors.resize(5);
    EXPECT_THROW(repairForVoxelization(c), InputError);
}

namespace {

/// The vertices and faces of an ASCII PLY whose vertex lines begin with x y z.
bool readAsciiPly(const std::string& path, MeshPart& m) {
    std::ifstream in(path);
    if (!in) return false;
    std::string line;
    size_t vertices = 0, faces = 0, vertexProperties = 0;
    bool inVertex = false;
    while (std::getline(in, line) && line.rfind("end_header", 0) != 0) {
        std::istringstream words(line);
        std::string a, b;
        words >> a >> b;
        if (a == "element") {
            inVertex = b == "vertex";
            words >> (inVertex ? vertices : faces);
        } else if (a == "property" && inVertex) {
            ++vertexProperties;
        }
    }
    m.positions.resize(vertices);
    for (size_t v = 0; v < vertices; ++v) {
        double skip;
        in >> m.positions[v].x >> m.positions[v].y >> m.positions[v].z;
        for (size_t p = 3; p < vertexProperties; ++p)
            in >> skip;
    }
    m.triangles.reserve(faces);
    for (size_t f = 0; f < faces; ++f) {
        size_t count = 0;
        in >> count;
        std::vector<uint32_t> idx(count);
        for (uint32_t& i : idx)
            in >> i;
        for (size_t k = 1; k + 1 < count; ++k)
            m.triangles.push_back({idx[0], idx[k], idx[k + 1]});
    }
    return bool(in);
}

} // namespace

TEST(MeshRepair, StanfordBunnyBecomesClosed) {
    const std::string path = METAMER_SOURCE_DIR "/../shared/data/meshes/scanned/bun_zipper.ply";
    MeshPart m;
    if (!readAsciiPly(path, m)) GTEST_SKIP() << "no " << path;
    const size_t trianglesBefore = m.triangles.size();
    const MeshRepairReport r = repairForVoxelization(m);
    std::cout << "bunny: " << trianglesBefore << " triangles, " << r.degenerateTrianglesRemoved
              << " degenerate, " << r.trianglesFlipped << " flipped, " << r.components
              << " components, " << r.componentsInverted << " inverted, " << r.boundaryEdges
              << " boundary edges, " << r.holesClosed << " holes closed with "
              << r.capTrianglesAdded << " triangles, volume " << signedVolume(m) << "\n";
    EXPECT_TRUE(r.closedAndOriented);
    EXPECT_TRUE(balancedByPosition(m));
    EXPECT_GT(r.holesClosed, 0u); // the scan is open at the base
    EXPECT_GT(signedVolume(m), 0.0);
    // Far outside, the repaired surface must not wind at all.
    glm::dvec3 hi(-1e30);
    for (const glm::dvec3& p : m.positions)
        hi = glm::max(hi, p);
    EXPECT_NEAR(windingNumber(m, hi + glm::dvec3(0.01)), 0.0, 1e-6);
}

TEST(MeshRepair, MillionTriangleTorusTimed) {
    // A torus grid: closed, 2·N·M triangles. About 10% of the triangles are flipped and 50
    // isolated ones removed; repair must restore the exact original volume (a triangular hole
    // is capped by the removed triangle itself).
    const int N = 1000, M = 500;
    const double R = 3.0, rr = 1.0;
    MeshPart m;
    for (int i = 0; i < N; ++i)
        for (int j = 0; j < M; ++j) {
            const double u = 2 * M_PI * i / N, v = 2 * M_PI * j / M;
            m.positions.push_back({(R + rr * std::cos(v)) * std::cos(u),
                                   (R + rr * std::cos(v)) * std::sin(u), rr * std::sin(v)});
        }
    auto id = [&](int i, int j) { return uint32_t((i % N) * M + (j % M)); };
    for (int i = 0; i < N; ++i)
        for (int j = 0; j < M; ++j) {
            m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
    const double volume = signedVolume(m);
    ASSERT_GT(volume, 0.0);
    std::mt19937 rng(/*seed=*/7);
    std::bernoulli_distribution flip(0.1);
    std::vector<glm::uvec3> kept;
    size_t removed = 0, flipped = 0;
    for (size_t t = 0; t < m.triangles.size(); ++t) {
        const bool flipIt = flip(rng);
        if (t % 20011 == 5000 && removed < 50) {
            ++removed;
            continue;
        }
        kept.push_back(m.triangles[t]);
        if (flipIt) {
            std::swap(kept.back().y, kept.back().z);
            ++flipped;
        }
    }
    m.triangles.swap(kept);

    const auto start = std::chrono::steady_clock::now();
    const std::clock_t cpuStart = std::clock();
    const MeshRepairReport r = repairForVoxelization(m);
    const double cpu = double(std::clock() - cpuStart) / CLOCKS_PER_SEC;
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::cout << "repair of " << m.triangles.size() - r.capTrianglesAdded << " triangles: " << wall
              << " s wall, " << cpu << " s cpu\n";
    EXPECT_EQ(r.holesClosed, removed);
    EXPECT_EQ(r.capTrianglesAdded, removed);
    EXPECT_EQ(r.trianglesFlipped, flipped);
    EXPECT_EQ(r.components, 1u);
    EXPECT_EQ(r.componentsInverted, 0u);
    EXPECT_TRUE(r.closedAndOriented);
    EXPECT_NEAR(signedVolume(m), volume, 1e-9 * volume);
}
