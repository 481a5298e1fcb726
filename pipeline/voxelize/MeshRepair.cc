/// @file MeshRepair.cc
/// @brief Degenerate removal, orientation, hole capping and outward turning (see MeshRepair.h).
///
/// Topology is computed on *welded* vertex ids: vertices with exactly equal positions share one
/// id (files split vertices at UV and colour seams). The welding is internal; the mesh keeps its
/// own indices, so vertex colours and every other attribute keep their meaning.
///
/// Every step is a sort or a linear pass over arrays indexed by triangle, so the whole repair is
/// O(T log T) time and O(T + V) memory, and its result depends only on the input (never on hash
/// or pointer order): ties are always broken by triangle index.
#include <metamer/voxelize/MeshRepair.h>

#include <metamer/core/Error.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

namespace metamer {
namespace {

constexpr uint32_t kNone = UINT32_MAX;

/// One use of an undirected edge {lo, hi} (welded ids, lo < hi) by a triangle; 12 bytes, as
/// there are three per triangle.
struct EdgeUse {
    uint32_t lo, hi;
    uint32_t packed; ///< tri << 3 | slot << 1 | forward
    /// slot labels which of the triangle's three edges this is (an index into the neighbour
    /// table); forward is 1 while the triangle, as currently oriented, runs lo -> hi.
    EdgeUse(uint32_t lo_, uint32_t hi_, uint32_t tri, int slot, bool forward)
        : lo(lo_), hi(hi_), packed(tri << 3 | uint32_t(slot) << 1 | uint32_t(forward)) {}
    EdgeUse() = default;
    uint32_t tri() const { return packed >> 3; }
    int slot() const { return int(packed >> 1) & 3; }
    bool forward() const { return packed & 1; }
    bool sameEdge(const EdgeUse& o) const { return lo == o.lo && hi == o.hi; }
};

/// Edge, then triangle: the order every pass relies on for determinism.
bool operator<(const EdgeUse& a, const EdgeUse& b) {
    if (a.lo != b.lo) return a.lo < b.lo;
    if (a.hi != b.hi) return a.hi < b.hi;
    return a.packed < b.packed;
}

/// Triangle indices must fit EdgeUse::packed.
constexpr size_t kMaxTriangles = size_t(1) << 29;

/// An open edge to be covered by a cap: the cap must run from -> to, the reverse of the owner
/// triangle's surplus half-edge to -> from.
struct MissingHalfEdge {
    uint32_t from, to; ///< welded ids
    uint32_t owner;    ///< triangle whose attributes the cap copies
};

/// The mesh with its welded view; all steps below read and modify it.
struct RepairState {
    MeshPart& mesh;
    std::vector<uint32_t> weld; ///< per mesh vertex: its welded id
    uint32_t weldedCount = 0;
    std::vector<uint32_t> weldedRep; ///< per welded id: its lowest-indexed mesh vertex

    const glm::dvec3& position(uint32_t welded) const { return mesh.positions[weldedRep[welded]]; }

    uint32_t w(uint32_t tri, int corner) const { return weld[mesh.triangles[tri][corner]]; }

    /// Reverses a triangle by swapping its corners 1 and 2 (and their texcoords).
    void flip(uint32_t tri) {
        std::swap(mesh.triangles[tri].y, mesh.triangles[tri].z);
        if (!mesh.cornerTexcoords.empty())
            std::swap(mesh.cornerTexcoords[3 * size_t(tri) + 1],
                      mesh.cornerTexcoords[3 * size_t(tri) + 2]);
    }

    /// The corner (0..2) of tri whose welded id is v; the caller knows it exists.
    int cornerOf(uint32_t tri, uint32_t v) const {
        return w(tri, 0) == v ? 0 : (w(tri, 1) == v ? 1 : 2);
    }
};

void checkInput(const MeshPart& mesh) {
    const std::string where =
        "repair mesh: " + (mesh.sourceFile.empty() ? std::string("(memory)") : mesh.sourceFile) +
        ": ";
    const size_t nv = mesh.positions.size(), nt = mesh.triangles.size();
    if (nt >= kMaxTriangles || nv >= kMaxTriangles)
        throw InputError(where + std::to_string(nt) + " triangles and " + std::to_string(nv) +
                         " vertices: this step supports fewer than 2^29 of each");
    for (size_t t = 0; t < nt; ++t)
        for (int k = 0; k < 3; ++k)
            if (mesh.triangles[t][k] >= nv)
                throw InputError(where + "triangle " + std::to_string(t) + " refers to vertex " +
                                 std::to_string(mesh.triangles[t][k]) + ", but there are " +
                                 std::to_string(nv) + " vertices");
    // Attribute arrays are empty or exactly as long as the header of Mesh.h says.
    auto checkSize = [&](size_t have, size_t want, const std::string& what) {
        if (have != 0 && have != want)
            throw InputError(where + "has " + std::to_string(have) + " " + what +
                             ", expected 0 or " + std::to_string(want));
    };
    checkSize(mesh.vertexColors.size(), nv, "vertex colours (one per vertex)");
    checkSize(mesh.faceColors.size(), nt, "face colours (one per triangle)");
    checkSize(mesh.cornerTexcoords.size(), 3 * nt, "corner texcoords (three per triangle)");
    checkSize(mesh.faceMaterial.size(), nt, "face materials (one per triangle)");
}

/// The bits of a coordinate, with -0 taken as +0 (they compare equal, so they must weld).
uint64_t coordinateBits(double x) {
    x = x == 0.0 ? 0.0 : x;
    uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    return bits;
}

/// A 64-bit mix of a position's bits (splitmix64 finaliser per coordinate). Only used to bring
/// equal positions together in a sort of 16-byte records; equality is then checked exactly.
uint64_t positionKey(const glm::dvec3& p) {
    uint64_t h = 0x9e3779b97f4a7c15ull;
    for (int k = 0; k < 3; ++k) {
        uint64_t z = coordinateBits(p[k]) + h;
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
        h = z ^ (z >> 31);
    }
    return h;
}

/// Step 0: welded ids for exactly equal positions. Records (key, index) are sorted, each run of
/// equal keys is split by exact position, and every vertex takes the id of the lowest-indexed
/// vertex of its class; ids are numbered in index order, which keeps the mesh's own locality
/// for the passes that follow and makes the result independent of the key function.
void weldVertices(RepairState& s) {
    const auto& positions = s.mesh.positions;
    const size_t n = positions.size();
    std::vector<std::pair<uint64_t, uint32_t>> keyed(n);
    for (size_t i = 0; i < n; ++i)
        keyed[i] = {positionKey(positions[i]), uint32_t(i)};
    std::sort(keyed.begin(), keyed.end());
    std::vector<uint32_t> representative(n);
    auto positionLess = [&](const std::pair<uint64_t, uint32_t>& a,
                            const std::pair<uint64_t, uint32_t>& b) {
        const glm::dvec3 &pa = positions[a.second], &pb = positions[b.second];
        if (pa.x != pb.x) return pa.x < pb.x;
        if (pa.y != pb.y) return pa.y < pb.y;
        if (pa.z != pb.z) return pa.z < pb.z;
        return a.second < b.second;
    };
    for (size_t i = 0; i < n;) {
        size_t j = i + 1;
        while (j < n && keyed[j].first == keyed[i].first)
            ++j;
        if (j - i > 1) std::sort(keyed.begin() + i, keyed.begin() + j, positionLess); // rare
        for (size_t k = i; k < j; ++k) {
            const bool sameAsPrevious =
                k > i && positions[keyed[k].second] == positions[keyed[k - 1].second];
            representative[keyed[k].second] =
                sameAsPrevious ? representative[keyed[k - 1].second] : keyed[k].second;
        }
        i = j;
    }
    s.weld.assign(n, 0);
    s.weldedRep.clear();
    for (size_t i = 0; i < n; ++i) {
        if (representative[i] == i) {
            s.weld[i] = uint32_t(s.weldedRep.size());
            s.weldedRep.push_back(uint32_t(i));
        } else {
            s.weld[i] = s.weld[representative[i]]; // representative[i] < i: already numbered
        }
    }
    s.weldedCount = uint32_t(s.weldedRep.size());
}

/// Step 1: drop triangles with a repeated welded vertex or an exactly zero cross product,
/// keeping every per-triangle attribute aligned.
size_t removeDegenerate(RepairState& s) {
    MeshPart& m = s.mesh;
    size_t kept = 0;
    for (size_t t = 0; t < m.triangles.size(); ++t) {
        const uint32_t a = s.w(uint32_t(t), 0), b = s.w(uint32_t(t), 1), c = s.w(uint32_t(t), 2);
        if (a == b || b == c || a == c) continue;
        const glm::dvec3& p0 = s.position(a);
        const glm::dvec3 n = glm::cross(s.position(b) - p0, s.position(c) - p0);
        if (n.x == 0.0 && n.y == 0.0 && n.z == 0.0) continue;
        if (kept != t) {
            m.triangles[kept] = m.triangles[t];
            if (!m.faceColors.empty()) m.faceColors[kept] = m.faceColors[t];
            if (!m.faceMaterial.empty()) m.faceMaterial[kept] = m.faceMaterial[t];
            if (!m.cornerTexcoords.empty())
                for (int k = 0; k < 3; ++k)
                    m.cornerTexcoords[3 * kept + k] = m.cornerTexcoords[3 * t + k];
        }
        ++kept;
    }
    const size_t removed = m.triangles.size() - kept;
    m.triangles.resize(kept);
    if (!m.faceColors.empty()) m.faceColors.resize(kept);
    if (!m.faceMaterial.empty()) m.faceMaterial.resize(kept);
    if (!m.cornerTexcoords.empty()) m.cornerTexcoords.resize(3 * kept);
    return removed;
}

/// The edge uses of triangles [first, last), sorted: a counting sort on lo (O(T + V)), then an
/// insertion sort of each lo's run, which is short (a vertex's edges) and in triangle order.
std::vector<EdgeUse> sortedEdgeUses(const RepairState& s, uint32_t first, uint32_t last) {
    std::vector<uint32_t> start(size_t(s.weldedCount) + 1, 0);
    for (uint32_t t = first; t < last; ++t)
        for (int k = 0; k < 3; ++k)
            ++start[std::min(s.w(t, k), s.w(t, (k + 1) % 3)) + 1];
    std::partial_sum(start.begin(), start.end(), start.begin());
    std::vector<EdgeUse> uses(3 * size_t(last - first));
    std::vector<uint32_t> fill(start.begin(), start.end() - 1);
    for (uint32_t t = first; t < last; ++t)
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = s.w(t, k), b = s.w(t, (k + 1) % 3);
            const uint32_t lo = std::min(a, b);
            uses[fill[lo]++] = EdgeUse(lo, std::max(a, b), t, k, a < b);
        }
    for (size_t v = 0; v < s.weldedCount; ++v)
        for (size_t i = size_t(start[v]) + 1; i < start[v + 1]; ++i)
            for (size_t j = i; j > start[v] && uses[j] < uses[j - 1]; --j)
                std::swap(uses[j], uses[j - 1]);
    return uses;
}

/// Every edge use of the mesh, as two sorted lists: the input's triangles, and the caps added
/// later (few, with higher triangle indices), so adding caps never copies the large list.
struct EdgeTable {
    std::vector<EdgeUse> mesh, caps;

    /// Calls f(first, last) with the uses of each undirected edge in turn, in edge order, each
    /// run in triangle order.
    template <typename F> void forEachEdge(F&& f) const {
        std::vector<EdgeUse> both;
        auto runEnd = [](const std::vector<EdgeUse>& v, size_t k) {
            size_t e = k + 1;
            while (e < v.size() && v[e].sameEdge(v[k]))
                ++e;
            return e;
        };
        size_t i = 0, j = 0;
        while (i < mesh.size() || j < caps.size()) {
            bool inMesh = i < mesh.size(), inCaps = j < caps.size();
            if (inMesh && inCaps && !mesh[i].sameEdge(caps[j])) {
                inMesh = mesh[i] < caps[j];
                inCaps = !inMesh;
            }
            if (inMesh && inCaps) { // caps' triangles come after the mesh's: concatenation sorts
                const size_t ei = runEnd(mesh, i), ej = runEnd(caps, j);
                both.assign(mesh.begin() + i, mesh.begin() + ei);
                both.insert(both.end(), caps.begin() + j, caps.begin() + ej);
                f(both.data(), both.data() + both.size());
                i = ei;
                j = ej;
            } else if (inMesh) {
                const size_t e = runEnd(mesh, i);
                f(mesh.data() + i, mesh.data() + e);
                i = e;
            } else {
                const size_t e = runEnd(caps, j);
                f(caps.data() + j, caps.data() + e);
                j = e;
            }
        }
    }

    /// Toggles the direction of the uses of every marked triangle.
    void flip(const std::vector<uint8_t>& mustFlip) {
        for (std::vector<EdgeUse>* list : {&mesh, &caps})
            for (EdgeUse& u : *list)
                u.packed ^= mustFlip[u.tri()];
    }
};

/// Per triangle edge slot: the neighbour across a manifold edge (used by exactly two
/// triangles) as (tri << 1) | mustDiffer, where mustDiffer says the two triangles currently
/// disagree in orientation; kNone across open and non-manifold edges.
std::vector<uint32_t> manifoldNeighbours(const EdgeTable& edges, size_t triCount) {
    std::vector<uint32_t> nb(3 * triCount, kNone);
    edges.forEachEdge([&](const EdgeUse* first, const EdgeUse* last) {
        if (last - first != 2) return;
        const EdgeUse &a = first[0], &b = first[1];
        // Consistent neighbours run the shared edge in opposite directions.
        const uint32_t disagree = a.forward() == b.forward() ? 1u : 0u;
        nb[3 * size_t(a.tri()) + a.slot()] = (b.tri() << 1) | disagree;
        nb[3 * size_t(b.tri()) + b.slot()] = (a.tri() << 1) | disagree;
    });
    return nb;
}

/// Breadth-first search over manifold edges from the lowest unvisited triangle. Labels
/// components and decides per triangle whether it must be flipped to agree with its component;
/// with preferMajority the orientation most of the component already has wins (ties: the seed's),
/// so the flip count is the number of triangles that really disagreed.
uint32_t orientComponents(const std::vector<uint32_t>& nb, size_t triCount, bool preferMajority,
                          std::vector<uint32_t>& component, std::vector<uint8_t>& mustFlip) {
    component.assign(triCount, kNone);
    mustFlip.assign(triCount, 0);
    std::vector<uint32_t> members;
    uint32_t count = 0;
    for (size_t seed = 0; seed < triCount; ++seed) {
        if (component[seed] != kNone) continue;
        const uint32_t id = count++;
        members.assign(1, uint32_t(seed));
        component[seed] = id;
        size_t flipped = 0;
        for (size_t i = 0; i < members.size(); ++i) {
            const uint32_t t = members[i];
            for (int k = 0; k < 3; ++k) {
                const uint32_t n = nb[3 * size_t(t) + k];
                if (n == kNone) continue;
                const uint32_t u = n >> 1;
                if (component[u] != kNone) continue; // a conflict here means non-orientable
                component[u] = id;
                mustFlip[u] = mustFlip[t] ^ uint8_t(n & 1);
                flipped += mustFlip[u];
                members.push_back(u);
            }
        }
        if (preferMajority && 2 * flipped > members.size())
            for (const uint32_t t : members)
                mustFlip[t] ^= 1;
    }
    return count;
}

/// Flips the marked triangles and keeps the edge uses' directions in step. Returns the count.
size_t applyFlips(RepairState& s, const std::vector<uint8_t>& mustFlip, EdgeTable& edges) {
    size_t count = 0;
    for (size_t t = 0; t < mustFlip.size(); ++t)
        if (mustFlip[t]) {
            s.flip(uint32_t(t));
            ++count;
        }
    if (count > 0) edges.flip(mustFlip);
    return count;
}

/// Uses lo -> hi minus uses hi -> lo.
long netUse(const EdgeUse* first, const EdgeUse* last) {
    long net = 0;
    for (const EdgeUse* u = first; u != last; ++u)
        net += u->forward() ? 1 : -1;
    return net;
}

/// Step 3a: the half-edges a cap must supply so every undirected edge is used equally often in
/// both directions, each with the triangle it borders. Sorted by (from, to, owner).
std::vector<MissingHalfEdge> missingHalfEdges(const EdgeTable& edges) {
    std::vector<MissingHalfEdge> missing;
    edges.forEachEdge([&](const EdgeUse* first, const EdgeUse* last) {
        const long net = netUse(first, last);
        if (net == 0) return;
        const bool surplusForward = net > 0; // the owners are the uses in the surplus direction
        long need = net > 0 ? net : -net;
        for (const EdgeUse* u = first; u != last && need > 0; ++u)
            if (u->forward() == surplusForward) {
                if (surplusForward)
                    missing.push_back({u->hi, u->lo, u->tri()});
                else
                    missing.push_back({u->lo, u->hi, u->tri()});
                --need;
            }
    });
    std::sort(missing.begin(), missing.end(), [](const auto& a, const auto& b) {
        if (a.from != b.from) return a.from < b.from;
        if (a.to != b.to) return a.to < b.to;
        return a.owner < b.owner;
    });
    return missing;
}

/// Step 3b: chains the missing half-edges into simple loops. Because every triangle enters and
/// leaves each of its vertices once, the missing half-edges enter and leave every vertex equally
/// often, so a walk can only end where it started. At a vertex with several unused outgoing
/// half-edges the walk takes the first in (to, owner) order; whenever it reaches a vertex
/// already on its path, the cycle since then is cut off as a loop, so loops never repeat a
/// vertex (two holes touching at a vertex become two loops whatever the choice).
std::vector<std::vector<uint32_t>> chainLoops(const std::vector<MissingHalfEdge>& missing,
                                              uint32_t weldedCount) {
    std::vector<std::vector<uint32_t>> loops;
    if (missing.empty()) return loops;
    // Outgoing half-edges of vertex v are missing[next[v] .. end[v]); next advances past used
    // ones, which are always a prefix because the walk always takes the first unused.
    std::vector<uint32_t> next(weldedCount, 0), end(weldedCount, 0);
    for (size_t i = missing.size(); i-- > 0;)
        next[missing[i].from] = uint32_t(i);
    for (size_t i = 0; i < missing.size(); ++i)
        end[missing[i].from] = uint32_t(i + 1);
    std::vector<uint32_t> onPath(weldedCount, kNone); // vertex -> index of its edge in path
    std::vector<uint32_t> path;                       // missing half-edge ids
    for (size_t e0 = 0; e0 < missing.size(); ++e0) {
        uint32_t v = missing[e0].from;
        if (next[v] > e0) continue; // used by an earlier walk (used ones are a prefix)
        path.clear();
        onPath[v] = 0;
        while (next[v] < end[v]) {
            const uint32_t e = next[v]++;
            path.push_back(e);
            v = missing[e].to;
            if (onPath[v] == kNone) {
                onPath[v] = uint32_t(path.size());
                continue;
            }
            const uint32_t k = onPath[v]; // path[k..] leaves v and comes back: a simple loop
            for (size_t i = k + 1; i < path.size(); ++i)
                onPath[missing[path[i]].from] = kNone;
            loops.emplace_back(path.begin() + k, path.end());
            path.resize(k);
        }
        // By balance the walk stops only back at its start with nothing left open; a partial
        // path (impossible for balanced input) is left uncapped and shows in closedAndOriented.
        onPath[v] = kNone;
        for (const uint32_t e : path)
            onPath[missing[e].from] = kNone;
    }
    return loops;
}

/// Step 3c: closes each loop with a fan around its centroid (one triangle for three vertices).
/// Each cap triangle borders one loop edge and copies that edge's owner triangle: its face
/// colour, material, the mesh vertex indices it uses at the two edge ends, and their texcoords;
/// the centroid corner gets the midpoint of those texcoords (so the cap repeats the boundary's
/// colour rather than sampling unrelated texture) and the centroid vertex the mean of the loop's
/// vertex colours.
size_t capLoops(RepairState& s, const std::vector<MissingHalfEdge>& missing,
                const std::vector<std::vector<uint32_t>>& loops) {
    MeshPart& m = s.mesh;
    const bool colours = !m.vertexColors.empty(), texcoords = !m.cornerTexcoords.empty();
    size_t added = 0;
    auto addTriangle = [&](const glm::uvec3& tri, uint32_t owner, const glm::vec2* uv) {
        m.triangles.push_back(tri);
        // Copies first: push_back of an element of the same vector would alias on growth.
        if (!m.faceColors.empty()) {
            const glm::vec4 colour = m.faceColors[owner];
            m.faceColors.push_back(colour);
        }
        if (!m.faceMaterial.empty()) {
            const int32_t material = m.faceMaterial[owner];
            m.faceMaterial.push_back(material);
        }
        if (texcoords)
            for (int k = 0; k < 3; ++k)
                m.cornerTexcoords.push_back(uv[k]);
        ++added;
    };
    // The owner's mesh vertex and texcoord at the welded vertex v.
    auto vertexIn = [&](uint32_t owner, uint32_t v) {
        return m.triangles[owner][s.cornerOf(owner, v)];
    };
    auto uvIn = [&](uint32_t owner, uint32_t v) {
        return texcoords ? m.cornerTexcoords[3 * size_t(owner) + s.cornerOf(owner, v)]
                         : glm::vec2(0.0f);
    };
    for (const auto& loop : loops) {
        const MissingHalfEdge& first = missing[loop[0]];
        if (loop.size() == 3) {
            const uint32_t third = missing[loop[1]].to;
            const glm::vec2 a = uvIn(first.owner, first.from), b = uvIn(first.owner, first.to);
            const glm::vec2 uv[3] = {a, b, 0.5f * (a + b)};
            addTriangle({vertexIn(first.owner, first.from), vertexIn(first.owner, first.to),
                         vertexIn(missing[loop[1]].owner, third)},
                        first.owner, uv);
            continue;
        }
        // Centroid relative to the first vertex, for precision far from the origin.
        const glm::dvec3 origin = s.position(first.from);
        glm::dvec3 sum(0.0);
        glm::dvec4 colourSum(0.0);
        for (const uint32_t e : loop) {
            const MissingHalfEdge& h = missing[e];
            sum += s.position(h.from) - origin;
            if (colours) colourSum += glm::dvec4(m.vertexColors[vertexIn(h.owner, h.from)]);
        }
        const double n = double(loop.size());
        const uint32_t centre = uint32_t(m.positions.size());
        m.positions.push_back(origin + sum / n);
        if (colours) m.vertexColors.push_back(glm::vec4(colourSum / n));
        s.weld.push_back(s.weldedCount++);
        s.weldedRep.push_back(centre);
        for (const uint32_t e : loop) {
            const MissingHalfEdge& h = missing[e];
            const glm::vec2 a = uvIn(h.owner, h.from), b = uvIn(h.owner, h.to);
            const glm::vec2 uv[3] = {0.5f * (a + b), a, b};
            addTriangle({centre, vertexIn(h.owner, h.from), vertexIn(h.owner, h.to)}, h.owner, uv);
        }
    }
    return added;
}

/// Small union-find over component ids.
struct DisjointSets {
    std::vector<uint32_t> parent;
    explicit DisjointSets(uint32_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
    uint32_t find(uint32_t x) {
        while (parent[x] != x)
            x = parent[x] = parent[parent[x]];
        return x;
    }
    void unite(uint32_t a, uint32_t b) {
        a = find(a);
        b = find(b);
        if (a != b) parent[std::max(a, b)] = std::min(a, b); // lowest id as root: deterministic
    }
};

/// Marks every group id (groupOf[triangle]) that uses some edge unequally in its two directions.
void markUnbalanced(const EdgeTable& edges, const std::vector<uint32_t>& groupOf,
                    std::vector<uint8_t>& unbalanced) {
    std::vector<std::pair<uint32_t, int>> nets;
    edges.forEachEdge([&](const EdgeUse* first, const EdgeUse* last) {
        const uint32_t g0 = groupOf[first->tri()];
        if (last - first == 2 && groupOf[first[1].tri()] == g0) { // the usual case
            if (first[0].forward() == first[1].forward()) unbalanced[g0] = 1;
            return;
        }
        nets.clear();
        for (const EdgeUse* u = first; u != last; ++u)
            nets.emplace_back(groupOf[u->tri()], u->forward() ? 1 : -1);
        std::sort(nets.begin(), nets.end());
        for (size_t i = 0; i < nets.size();) {
            int net = 0;
            size_t j = i;
            for (; j < nets.size() && nets[j].first == nets[i].first; ++j)
                net += nets[j].second;
            if (net != 0) unbalanced[nets[i].first] = 1;
            i = j;
        }
    });
}

} // namespace

MeshRepairReport repairForVoxelization(MeshPart& mesh) {
    checkInput(mesh);
    MeshRepairReport report;
    RepairState s{mesh, {}, 0, {}};

    weldVertices(s);
    report.degenerateTrianglesRemoved = removeDegenerate(s);

    // Step 2: consistent orientation across manifold edges.
    const uint32_t originalCount = uint32_t(mesh.triangles.size());
    EdgeTable edges;
    edges.mesh = sortedEdgeUses(s, 0, originalCount);
    std::vector<uint32_t> component;
    std::vector<uint8_t> mustFlip;
    // Without caps the components and their manifold edges stay as they are, so step 4 reuses
    // these labels.
    uint32_t componentCount =
        orientComponents(manifoldNeighbours(edges, originalCount), originalCount,
                         /*preferMajority=*/true, component, mustFlip);
    report.trianglesFlipped = applyFlips(s, mustFlip, edges);

    // Step 3: cap what is still open.
    const std::vector<MissingHalfEdge> missing = missingHalfEdges(edges);
    report.boundaryEdges = missing.size();
    const auto loops = chainLoops(missing, s.weldedCount);
    report.holesClosed = loops.size();
    if (mesh.triangles.size() + missing.size() >= kMaxTriangles) // caps <= missing half-edges
        throw InputError("repair mesh: " + mesh.sourceFile + ": closing " +
                         std::to_string(loops.size()) + " holes would exceed 2^29 triangles");
    report.capTrianglesAdded = capLoops(s, missing, loops);
    edges.caps = sortedEdgeUses(s, originalCount, uint32_t(mesh.triangles.size()));

    // Step 4: components of the capped mesh. Components open on their own (across non-manifold
    // edges) are grouped with the open components they share edges with; each group that is
    // closed is one unit to turn outward.
    const size_t triCount = mesh.triangles.size();
    if (report.capTrianglesAdded > 0) {
        componentCount = orientComponents(manifoldNeighbours(edges, triCount), triCount,
                                          /*preferMajority=*/false, component, mustFlip);
        // Caps agree with their neighbours by construction, so this flips nothing unless the
        // mesh is non-orientable; it keeps the bookkeeping exact either way.
        report.trianglesFlipped += applyFlips(s, mustFlip, edges);
    }

    std::vector<uint8_t> openAlone(componentCount, 0);
    markUnbalanced(edges, component, openAlone);
    DisjointSets sets(componentCount);
    edges.forEachEdge([&](const EdgeUse* first, const EdgeUse* last) {
        uint32_t firstOpen = kNone;
        for (const EdgeUse* u = first; u != last; ++u) {
            const uint32_t c = component[u->tri()];
            if (!openAlone[c]) continue;
            if (firstOpen == kNone)
                firstOpen = c;
            else
                sets.unite(firstOpen, c);
        }
    });
    std::vector<uint32_t> unitOfComponent(componentCount, kNone);
    uint32_t unitCount = 0;
    for (uint32_t c = 0; c < componentCount; ++c) {
        const uint32_t root = sets.find(c);
        if (unitOfComponent[root] == kNone) unitOfComponent[root] = unitCount++;
        unitOfComponent[c] = unitOfComponent[root];
    }
    std::vector<uint32_t> unit(triCount);
    for (size_t t = 0; t < triCount; ++t)
        unit[t] = unitOfComponent[component[t]];
    std::vector<uint8_t> unitOpen(unitCount, 0);
    markUnbalanced(edges, unit, unitOpen);
    report.components = unitCount;

    // Signed volume about each unit's corner centroid: the sum is origin-independent for a
    // closed surface, and a nearby origin keeps the triple products small and precise.
    std::vector<glm::dvec3> centre(unitCount, glm::dvec3(0.0));
    std::vector<size_t> cornerCount(unitCount, 0);
    for (size_t t = 0; t < triCount; ++t) {
        const glm::uvec3& tri = mesh.triangles[t];
        centre[unit[t]] += mesh.positions[tri.x] + mesh.positions[tri.y] + mesh.positions[tri.z];
        cornerCount[unit[t]] += 3;
    }
    for (uint32_t u = 0; u < unitCount; ++u)
        centre[u] /= double(cornerCount[u]);
    std::vector<double> volume(unitCount, 0.0);
    for (size_t t = 0; t < triCount; ++t) {
        const glm::uvec3& tri = mesh.triangles[t];
        const glm::dvec3& c = centre[unit[t]];
        volume[unit[t]] +=
            glm::dot(mesh.positions[tri.x] - c,
                     glm::cross(mesh.positions[tri.y] - c, mesh.positions[tri.z] - c));
    }
    std::vector<uint8_t> invertUnit(unitCount, 0);
    for (uint32_t u = 0; u < unitCount; ++u)
        if (!unitOpen[u] && volume[u] < 0.0) {
            invertUnit[u] = 1;
            ++report.componentsInverted;
        }
    for (size_t t = 0; t < triCount; ++t)
        mustFlip[t] = invertUnit[unit[t]];
    applyFlips(s, mustFlip, edges);

    // Step 5.
    report.closedAndOriented = true;
    edges.forEachEdge([&](const EdgeUse* first, const EdgeUse* last) {
        if (netUse(first, last) != 0) report.closedAndOriented = false;
    });
    return report;
}

} // namespace metamer
