// Oracles for the slice stream: every voxel's distance against a brute force over all surface
// voxels of its object, payloads that are such voxels at exactly that distance, the payload
// table against the grids, and byte-identical slices across thread counts and z ranges.
#include "../voxelize/VoxelizeTestUtil.h"

#include <metamer/core/Error.h>
#include <metamer/io/SurfaceVolume.h>
#include <metamer/io/TextureSampler.h>
#include <metamer/slab/SliceStream.h>
#include <metamer/voxelize/Voxelize.h>

#include <openvdb/tools/Prune.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <unistd.h>

using namespace metamer;
using namespace metamer::test;

namespace {

constexpr double kTolMm = 1e-5;

// The J750 voxel scaled down so that scenes of about 1 mm stay 40–80 voxels along each axis.
const glm::dvec3 kVoxel = glm::dvec3(kJ750VoxelMm[0], kJ750VoxelMm[1], kJ750VoxelMm[2]) * 0.45;

VoxelizeObject object(const std::string& name, MeshPart mesh, int priority, glm::vec4 rgba) {
    VoxelizeObject o;
    o.name = name;
    o.source = name;
    o.priority = priority;
    o.mesh = std::move(mesh);
    o.rgba = rgba;
    return o;
}

SurfaceVolume run(std::vector<VoxelizeObject> objects, glm::dvec3 voxel = kVoxel) {
    VoxelizeSettings s;
    s.voxelSize = voxel;
    TextureSampler textures;
    return voxelize(objects, s, textures);
}

std::vector<Slice> streamAll(const SurfaceVolume& v, SliceStreamOptions options = {}) {
    SliceStream stream(v, options);
    std::vector<Slice> slices;
    Slice s;
    while (stream.next(s))
        slices.push_back(s);
    return slices;
}

// What the brute force needs: per object its surface voxels, and the owner of every voxel.
struct Oracle {
    const SurfaceVolume& v;
    std::map<int32_t, std::vector<openvdb::Coord>> surface;

    explicit Oracle(const SurfaceVolume& volume) : v(volume) {
        for (auto it = v.surface->cbeginValueOn(); it; ++it)
            surface[v.object->tree().getValue(it.getCoord())].push_back(it.getCoord());
    }
    double dist(const openvdb::Coord& p, const openvdb::Coord& q) const {
        const glm::dvec3 d = glm::dvec3(p.x() - q.x(), p.y() - q.y(), p.z() - q.z()) * v.voxelSize;
        return std::sqrt(glm::dot(d, d));
    }
    double nearest(const openvdb::Coord& p, int32_t id) const {
        const auto it = surface.find(id);
        if (it == surface.end()) return std::numeric_limits<double>::infinity();
        double best = std::numeric_limits<double>::infinity();
        const glm::dvec3 s2 = v.voxelSize * v.voxelSize;
        for (const openvdb::Coord& q : it->second) {
            const double dx = p.x() - q.x(), dy = p.y() - q.y(), dz = p.z() - q.z();
            best = std::min(best, dx * dx * s2.x + dy * dy * s2.y + dz * dz * s2.z);
        }
        return std::sqrt(best);
    }
};

// Checks every voxel of the slices (all of them, in z order from zBegin) against the oracle;
// returns the number of owned voxels checked.
uint64_t checkAgainstBruteForce(const SurfaceVolume& v, const PayloadTable& table,
                                const std::vector<Slice>& slices) {
    const Oracle oracle(v);
    std::atomic<uint64_t> owned{0}, failures{0};
    for (const Slice& s : slices) {
        EXPECT_EQ(s.width, v.dims.x);
        EXPECT_EQ(s.height, v.dims.y);
        tbb::parallel_for(0, s.height, [&](int32_t y) {
            openvdb::tree::ValueAccessor<const openvdb::Int32Tree> objects(v.object->tree());
            openvdb::tree::ValueAccessor<const openvdb::BoolTree> surf(v.surface->tree());
            for (int32_t x = 0; x < s.width; ++x) {
                const size_t c = size_t(y) * size_t(s.width) + size_t(x);
                const openvdb::Coord p(x, y, s.z);
                const int32_t id = objects.getValue(p);
                bool ok = s.object[c] == id;
                if (id == 0) {
                    ok = ok && s.distance[c] == 0.0f && s.payload[c] == kNoPayload;
                } else {
                    ++owned;
                    const double expected = oracle.nearest(p, id);
                    ok = ok && std::abs(s.distance[c] - expected) <= kTolMm &&
                         s.payload[c] < table.size();
                    if (ok) {
                        const openvdb::Coord q = table.voxel[s.payload[c]];
                        ok = table.object[s.payload[c]] == id && surf.isValueOn(q) &&
                             objects.getValue(q) == id &&
                             std::abs(oracle.dist(p, q) - expected) <= kTolMm;
                    }
                }
                if (!ok && failures++ < 10)
                    ADD_FAILURE() << "voxel " << p << " of object " << id << ": object "
                                  << s.object[c] << ", distance " << s.distance[c]
                                  << " mm (brute force " << (id ? oracle.nearest(p, id) : 0.0)
                                  << "), payload " << s.payload[c];
            }
        });
    }
    EXPECT_EQ(failures.load(), 0u);
    return owned;
}

void checkPayloadTable(const SurfaceVolume& v, const PayloadTable& t) {
    ASSERT_EQ(t.size(), size_t(v.surface->activeVoxelCount()));
    ASSERT_EQ(t.object.size(), t.size());
    ASSERT_EQ(t.rgba.size(), t.size());
    for (size_t i = 0; i < t.size(); ++i) {
        const openvdb::Coord& q = t.voxel[i];
        if (i > 0) {
            const openvdb::Coord& p = t.voxel[i - 1];
            ASSERT_TRUE(p.z() < q.z() ||
                        (p.z() == q.z() && (p.y() < q.y() || (p.y() == q.y() && p.x() < q.x()))))
                << "entry " << i << ": " << p << " then " << q;
        }
        ASSERT_TRUE(v.surface->tree().isValueOn(q)) << q;
        ASSERT_EQ(t.object[i], v.object->tree().getValue(q)) << q;
        const openvdb::Vec3s rgb = v.color->tree().getValue(q);
        ASSERT_EQ(t.rgba[i], glm::vec4(rgb.x(), rgb.y(), rgb.z(), v.alpha->tree().getValue(q)));
    }
}

bool sameBytes(const Slice& a, const Slice& b) {
    return a.z == b.z && a.width == b.width && a.height == b.height && a.object == b.object &&
           a.payload == b.payload && a.distance.size() == b.distance.size() &&
           std::memcmp(a.distance.data(), b.distance.data(), a.distance.size() * 4) == 0;
}

// A random scene in [0, 0.8]³ mm around one theme, plus random extra boxes and spheres.
std::vector<VoxelizeObject> randomScene(uint32_t seed) {
    std::mt19937 rng(seed);
    auto u = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
    auto colour = [&] {
        return glm::vec4(float(u(0, 1)), float(u(0, 1)), float(u(0, 1)), float(u(0, 1)));
    };
    std::vector<VoxelizeObject> objects;
    const glm::dvec3 lo(0.0), hi(0.8);
    switch (seed % 4) {
    case 0: { // nested: a sphere inside a box, the sphere wins
        const glm::dvec3 a(u(0.0, 0.1), u(0.0, 0.1), u(0.0, 0.1)),
            b(u(0.7, 0.8), u(0.7, 0.8), u(0.7, 0.8));
        objects.push_back(object("box", makeBox(a, b), 0, colour()));
        const glm::dvec3 c(u(0.3, 0.5), u(0.3, 0.5), u(0.3, 0.5));
        objects.push_back(object("sphere", makeSphere(c, u(0.1, 0.2), 3), 1, colour()));
        break;
    }
    case 1: { // two overlapping spheres
        const glm::dvec3 c(u(0.25, 0.4), u(0.25, 0.4), u(0.25, 0.4));
        const double r = u(0.15, 0.25);
        objects.push_back(object("s1", makeSphere(c, r, 3), int(rng() % 2), colour()));
        const glm::dvec3 d = c + glm::dvec3(u(0.1, 0.3), u(-0.1, 0.2), u(0.05, 0.3));
        objects.push_back(object("s2", makeSphere(d, u(0.12, 0.25), 3), int(rng() % 2), colour()));
        break;
    }
    case 2: { // a rod through a wall (a slab) and through a sphere, the rod wins
        const double x0 = u(0.3, 0.4);
        objects.push_back(object(
            "wall", makeBox({x0, 0.05, 0.05}, {x0 + u(0.08, 0.15), 0.75, 0.75}), 0, colour()));
        const glm::dvec3 c(u(0.55, 0.65), u(0.35, 0.45), u(0.35, 0.45));
        objects.push_back(object("ball", makeSphere(c, u(0.1, 0.15), 3), 0, colour()));
        const double y = u(0.3, 0.4), z = u(0.3, 0.45), w = u(0.05, 0.12);
        objects.push_back(object("rod", makeBox({0.1, y, z}, {0.8, y + w, z + w}), 2, colour()));
        break;
    }
    default: { // thin parts: a plate one or two voxels thick, a thin bar, a sphere
        const double t = kVoxel.z * u(1.05, 2.2);
        const double z0 = u(0.2, 0.5);
        objects.push_back(
            object("plate", makeBox({0.05, 0.05, z0}, {0.75, 0.7, z0 + t}), 0, colour()));
        const double tx = kVoxel.x * u(1.05, 2.2);
        objects.push_back(object("bar", makeBox({0.4, 0.1, 0.0}, {0.4 + tx, 0.5, 0.8}),
                                 int(rng() % 3), colour()));
        objects.push_back(
            object("sphere", makeSphere({u(0.2, 0.6), u(0.2, 0.6), u(0.2, 0.6)}, u(0.1, 0.2), 3),
                   int(rng() % 3), colour()));
        break;
    }
    }
    const int extra = int(rng() % 3);
    for (int e = 0; e < extra; ++e) {
        if (rng() % 2) {
            glm::dvec3 a(u(lo.x, 0.6), u(lo.y, 0.6), u(lo.z, 0.6));
            glm::dvec3 b = a + glm::dvec3(u(0.05, 0.3), u(0.05, 0.3), u(0.05, 0.3));
            objects.push_back(
                object("xbox", makeBox(a, glm::min(b, hi)), int(rng() % 3), colour()));
        } else {
            const glm::dvec3 c(u(0.15, 0.65), u(0.15, 0.65), u(0.15, 0.65));
            objects.push_back(
                object("xsphere", makeSphere(c, u(0.05, 0.15), 3), int(rng() % 3), colour()));
        }
    }
    return objects;
}

// The random scenes' voxel: half the seeds use a coarser, differently anisotropic one.
glm::dvec3 voxelOfSeed(uint32_t seed) {
    return seed % 2 ? kVoxel : glm::dvec3(0.031, 0.017, 0.023);
}

} // namespace

TEST(SliceStream, RandomScenesMatchBruteForce) {
    int shared = 0, solid = 0, objects = 0;
    for (uint32_t seed = 1; seed <= 12; ++seed) {
        SCOPED_TRACE("seed " + std::to_string(seed));
        const glm::dvec3 voxel = voxelOfSeed(seed);
        const SurfaceVolume v = run(randomScene(seed), voxel);
        for (const ObjectInfo& o : v.objects) {
            shared += o.boundaryShared;
            solid += o.hasSolidGrid;
            objects += o.ownedVoxels > 0;
        }
        SliceStream stream(v);
        checkPayloadTable(v, stream.payloads());
        std::vector<Slice> slices;
        Slice s;
        while (stream.next(s))
            slices.push_back(s);
        ASSERT_EQ(int(slices.size()), v.dims.z);
        const uint64_t owned = checkAgainstBruteForce(v, stream.payloads(), slices);
        uint64_t expected = 0;
        for (const ObjectInfo& o : v.objects)
            expected += o.ownedVoxels;
        EXPECT_EQ(owned, expected);
    }
    // The scenes exercise both kinds of track: solids owned in part by others, and solids
    // whose boundary others own.
    EXPECT_GE(shared, 4);
    EXPECT_GE(solid, 8);
    EXPECT_GE(objects, 30);
}

TEST(SliceStream, SubRangeEqualsTheSameSlicesOfAFullRun) {
    const SurfaceVolume v = run(randomScene(2));
    const std::vector<Slice> full = streamAll(v);
    const int32_t D = v.dims.z;
    for (const auto& range : {std::pair<int32_t, int32_t>{D / 3, D / 3 + 5},
                              {0, 1},
                              {D - 4, INT32_MAX},
                              {D / 2, D / 2 + 1}}) {
        SliceStreamOptions o;
        o.zBegin = range.first;
        o.zEnd = range.second;
        SliceStream stream(v, o);
        EXPECT_EQ(stream.zBegin(), range.first);
        EXPECT_EQ(stream.zEnd(), std::min(range.second, D));
        Slice s;
        int32_t z = range.first;
        while (stream.next(s)) {
            ASSERT_LT(z, D);
            EXPECT_TRUE(sameBytes(s, full[size_t(z)])) << "slice " << z;
            ++z;
        }
        EXPECT_EQ(z, std::min(range.second, D));
    }
}

// A stream that takes an earlier stream's working memory (releaseBuffers, as metamer print's
// bands do) gives the same slices; the one that gave it is spent.
TEST(SliceStream, ReusedBuffersGiveTheSameSlices) {
    const SurfaceVolume v = run(randomScene(5));
    const std::vector<Slice> full = streamAll(v);
    const int32_t D = v.dims.z;
    std::shared_ptr<SliceStreamBuffers> buffers;
    Slice s;
    for (const auto& range : {std::pair<int32_t, int32_t>{0, D / 2}, {D / 2, D}, {D / 4, D}}) {
        SliceStreamOptions o;
        o.zBegin = range.first;
        o.zEnd = range.second;
        o.buffers = buffers;
        SliceStream stream(v, o);
        for (int32_t z = range.first; z < range.second; ++z) {
            ASSERT_TRUE(stream.next(s)) << "slice " << z;
            EXPECT_TRUE(sameBytes(s, full[size_t(z)])) << "slice " << z;
        }
        buffers = stream.releaseBuffers();
        EXPECT_FALSE(stream.next(s));
    }
}

TEST(SliceStream, SameBytesForOneAndTwoThreads) {
    for (uint32_t seed : {3u, 6u}) {
        const SurfaceVolume v = run(randomScene(seed));
        std::vector<Slice> one, two;
        {
            const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
            one = streamAll(v);
        }
        {
            const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
            two = streamAll(v);
        }
        ASSERT_EQ(one.size(), two.size());
        for (size_t z = 0; z < one.size(); ++z)
            EXPECT_TRUE(sameBytes(one[z], two[z])) << z;
    }
}

// The print's shortcut against the exact stream: below the cap every capped voxel keeps its
// distance bits and payload, beyond it gets the cap and the object's cap payload; uncapped
// objects do not change; one worker and two give the same bytes.
TEST(SliceStream, CappedTracksKeepEveryDistanceBelowTheCap) {
    uint64_t near = 0, far = 0, uncapped = 0;
    for (uint32_t seed = 1; seed <= 12; ++seed) {
        SCOPED_TRACE("seed " + std::to_string(seed));
        const glm::dvec3 voxel = voxelOfSeed(seed);
        const SurfaceVolume v = run(randomScene(seed), voxel);
        const double cap = seed % 3 == 0 ? 0.04 : 0.08;
        const std::vector<Slice> exact = streamAll(v);
        std::vector<uint32_t> capPayload;
        std::vector<std::vector<Slice>> capped(2);
        for (int threads = 1; threads <= 2; ++threads) {
            const tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                                            size_t(threads));
            SliceStream stream(v);
            const PayloadTable& t = stream.payloads();
            // Every object but the second of each scene, at its first payload.
            int32_t maxId = 0;
            for (const ObjectInfo& o : v.objects)
                maxId = std::max(maxId, o.id);
            capPayload.assign(size_t(maxId) + 1, kNoPayload);
            for (size_t i = t.size(); i-- > 0;)
                if (t.object[i] != v.objects[1].id) capPayload[size_t(t.object[i])] = uint32_t(i);
            stream.setDistanceCap(cap, capPayload);
            Slice s;
            while (stream.next(s))
                capped[size_t(threads - 1)].push_back(s);
            EXPECT_THROW(stream.setDistanceCap(cap, capPayload), Error);
        }
        ASSERT_EQ(capped[0].size(), exact.size());
        ASSERT_EQ(capped[1].size(), exact.size());
        const float capDistance = std::sqrt(float(cap * cap));
        uint64_t failures = 0;
        for (size_t z = 0; z < exact.size(); ++z) {
            EXPECT_TRUE(sameBytes(capped[0][z], capped[1][z])) << "slice " << z;
            const Slice &e = exact[z], &c = capped[1][z];
            ASSERT_EQ(e.object, c.object);
            for (size_t i = 0; i < e.object.size(); ++i) {
                const int32_t id = e.object[i];
                if (id == 0) continue;
                const uint32_t p = capPayload[size_t(id)];
                const bool same = std::memcmp(&e.distance[i], &c.distance[i], 4) == 0 &&
                                  e.payload[i] == c.payload[i];
                bool ok;
                if (p == kNoPayload) {
                    ok = same;
                    ++uncapped;
                } else if (e.distance[i] < cap * (1 - 1e-6)) {
                    ok = same;
                    ++near;
                } else if (e.distance[i] > cap * (1 + 1e-6)) {
                    ok = c.distance[i] == capDistance && c.payload[i] == p;
                    ++far;
                } else {
                    ok = same || (c.distance[i] == capDistance && c.payload[i] == p);
                }
                if (!ok && failures++ < 10)
                    ADD_FAILURE() << "slice " << z << " voxel " << i << " of object " << id
                                  << ": exact " << e.distance[i] << " mm, payload " << e.payload[i]
                                  << "; capped " << c.distance[i] << " mm, payload "
                                  << c.payload[i];
            }
        }
        EXPECT_EQ(failures, 0u);
    }
    // Both sides of the cap, and uncapped objects beside capped ones, in quantity.
    EXPECT_GT(near, 50000u);
    EXPECT_GT(far, 20000u);
    EXPECT_GT(uncapped, 5000u);
}

TEST(SliceStream, ThinRodOfOneSurfaceColumnAndEmptySlicesBetweenObjects) {
    // A rod one voxel wide in x and y: one column, all of it surface. Two boxes far apart in z
    // leave empty slices between them; every object touches the grid boundary somewhere.
    const glm::dvec3 h = kVoxel * 0.5;
    std::vector<VoxelizeObject> objects;
    objects.push_back(object("rod",
                             makeBox({0.5 - h.x, 0.3 - h.y, 0.0}, {0.5 + h.x, 0.3 + h.y, 0.6}), 0,
                             glm::vec4(1, 0, 0, 1)));
    objects.push_back(
        object("low", makeBox({0.0, 0.0, 0.0}, {0.3, 0.4, 0.2}), 0, glm::vec4(0, 1, 0, 1)));
    objects.push_back(
        object("high", makeBox({0.1, 0.1, 0.45}, {0.4, 0.5, 0.6}), 0, glm::vec4(0, 0, 1, 0.5f)));
    const SurfaceVolume v = run(std::move(objects));
    ASSERT_EQ(v.objects.size(), 3u);
    EXPECT_EQ(v.objects[0].surfaceVoxels, v.objects[0].ownedVoxels); // every rod voxel is surface
    SliceStream stream(v);
    checkPayloadTable(v, stream.payloads());
    std::vector<Slice> slices;
    Slice s;
    int emptyWithRodOnly = 0;
    while (stream.next(s)) {
        slices.push_back(s);
        int owners = 0;
        for (size_t c = 0; c < s.object.size(); ++c)
            owners += s.object[c] != 0;
        emptyWithRodOnly += owners == 1; // the rod's single voxel, between the boxes
    }
    EXPECT_GT(emptyWithRodOnly, 5);
    checkAgainstBruteForce(v, stream.payloads(), slices);
}

TEST(SliceStream, EmptySlicesAreEmpty) {
    // Two objects separated along z: the slices between them hold nothing.
    std::vector<VoxelizeObject> objects;
    objects.push_back(object("a", makeSphere({0.3, 0.3, 0.2}, 0.2, 3), 0, glm::vec4(1)));
    objects.push_back(object("b", makeBox({0.1, 0.1, 0.6}, {0.5, 0.5, 0.8}), 0, glm::vec4(1)));
    const SurfaceVolume v = run(std::move(objects));
    const std::vector<Slice> slices = streamAll(v);
    int empty = 0;
    for (const Slice& s : slices) {
        bool none = true;
        for (size_t c = 0; c < s.object.size(); ++c)
            none = none && s.object[c] == 0 && s.distance[c] == 0.0f && s.payload[c] == kNoPayload;
        empty += none;
    }
    EXPECT_GT(empty, 5);
    SliceStream stream(v);
    checkAgainstBruteForce(v, stream.payloads(), slices);
}

namespace {

// A surface volume made by hand from solids given as predicates on voxel indices, following
// docs/formats.md: owner = the highest-priority solid, surface = owned voxels with a face
// neighbour outside the owner's solid (outside the grid counts as outside), solid.<ID> grids
// where others own part of a solid. Interior leaves are pruned into tiles as the voxelizer
// does.
struct HandSolid {
    int priority;
    std::function<bool(int, int, int)> inside;
};

SurfaceVolume handMade(glm::ivec3 dims, glm::dvec3 voxel, const std::vector<HandSolid>& solids) {
    SurfaceVolume v;
    v.voxelSize = voxel;
    v.dims = dims;
    v.transform = printTransform(voxel, v.originMm);
    v.object = openvdb::Int32Grid::create(0);
    v.surface = openvdb::BoolGrid::create(false);
    v.color = openvdb::Vec3SGrid::create(openvdb::Vec3s(0.0f));
    v.alpha = openvdb::FloatGrid::create(0.0f);
    const int n = int(solids.size());
    std::vector<openvdb::BoolGrid::Ptr> solidGrids(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
        ObjectInfo o;
        o.id = i + 1;
        o.name = "hand" + std::to_string(i + 1);
        o.priority = solids[size_t(i)].priority;
        v.objects.push_back(o);
        solidGrids[size_t(i)] = openvdb::BoolGrid::create(false);
        solidGrids[size_t(i)]->setName("solid." + std::to_string(i + 1));
    }
    auto in = [&](int i, int x, int y, int z) {
        return x >= 0 && y >= 0 && z >= 0 && x < dims.x && y < dims.y && z < dims.z &&
               solids[size_t(i)].inside(x, y, z);
    };
    auto owner = [&](int x, int y, int z) {
        int best = -1;
        for (int i = 0; i < n; ++i)
            if (in(i, x, y, z) &&
                (best < 0 || solids[size_t(i)].priority > solids[size_t(best)].priority))
                best = i;
        return best;
    };
    std::mt19937 rng(7);
    for (int z = 0; z < dims.z; ++z)
        for (int y = 0; y < dims.y; ++y)
            for (int x = 0; x < dims.x; ++x) {
                const int o = owner(x, y, z);
                const openvdb::Coord c(x, y, z);
                for (int i = 0; i < n; ++i) {
                    if (!in(i, x, y, z)) continue;
                    solidGrids[size_t(i)]->tree().setValueOn(c, true);
                    bool boundary = false;
                    for (int a = 0; a < 3; ++a)
                        for (int sgn = -1; sgn <= 1; sgn += 2) {
                            int q[3] = {x, y, z};
                            q[a] += sgn;
                            boundary = boundary || !in(i, q[0], q[1], q[2]);
                        }
                    if (i != o) {
                        v.objects[size_t(i)].hasSolidGrid = true;
                        v.objects[size_t(i)].boundaryShared |= boundary;
                        continue;
                    }
                    v.object->tree().setValueOn(c, i + 1);
                    v.objects[size_t(i)].ownedVoxels++;
                    if (!boundary) continue;
                    v.surface->tree().setValueOn(c, true);
                    v.color->tree().setValueOn(
                        c, openvdb::Vec3s(float(rng() % 256) / 255, 0.5f, 0.25f));
                    v.alpha->tree().setValueOn(c, float(rng() % 256) / 255);
                    v.objects[size_t(i)].surfaceVoxels++;
                }
            }
    openvdb::tools::prune(v.object->tree());
    for (int i = 0; i < n; ++i)
        if (v.objects[size_t(i)].hasSolidGrid) {
            openvdb::tools::prune(solidGrids[size_t(i)]->tree());
            v.solids.push_back(solidGrids[size_t(i)]);
        }
    return v;
}

} // namespace

TEST(SliceStream, SingleVoxelThickShellAndWhatItHolds) {
    // A spherical shell one voxel thick (every voxel of it is surface) around a ball of its own,
    // and a block that fills a corner of the grid (tiles in the object grid, touching three
    // faces of the bounding box).
    const glm::ivec3 dims(48, 40, 56);
    const glm::dvec3 voxel(0.0423, 0.0847, 0.027);
    const glm::dvec3 centre = glm::dvec3(24, 20, 28) * voxel;
    auto r = [=](int x, int y, int z) { return glm::length(glm::dvec3(x, y, z) * voxel - centre); };
    const double R = 0.7;
    const double t = voxel.z * 0.6; // thinner than any voxel: the shell is one voxel thick
    const SurfaceVolume v =
        handMade(dims, voxel,
                 {{0, [=](int x, int y, int z) { return std::abs(r(x, y, z) - R) < t; }},
                  {0, [=](int x, int y, int z) { return r(x, y, z) < 0.45; }},
                  {0, [=](int x, int y, int z) { return x >= 32 && y >= 28 && z >= 40; }}});
    // One voxel thick: no shell voxel is interior, so all of them are surface.
    EXPECT_EQ(v.objects[0].surfaceVoxels, v.objects[0].ownedVoxels);
    EXPECT_GT(v.objects[0].ownedVoxels, 1000u);
    EXPECT_GT(v.object->tree().activeTileCount(), 0u);
    SliceStream stream(v);
    checkPayloadTable(v, stream.payloads());
    std::vector<Slice> slices;
    Slice s;
    while (stream.next(s))
        slices.push_back(s);
    checkAgainstBruteForce(v, stream.payloads(), slices);
}

TEST(SliceStream, NestedObjectsDoNotBlockTheirHostsTrack) {
    // A ball full of small higher-priority blocks that stay clear of its boundary. The ball's
    // track follows its solid, through the blocks: tracks by owner alone would route some
    // voxels' paths around the blocks and overestimate their distance.
    const glm::ivec3 dims(48, 40, 56);
    const glm::dvec3 voxel(0.0423, 0.0847, 0.027);
    const glm::dvec3 centre = glm::dvec3(24, 20, 28) * voxel;
    const double R = 0.7;
    auto r = [=](int x, int y, int z) { return glm::length(glm::dvec3(x, y, z) * voxel - centre); };
    const SurfaceVolume v =
        handMade(dims, voxel,
                 {{0, [=](int x, int y, int z) { return r(x, y, z) < R; }},
                  {1, [=](int x, int y, int z) {
                       return r(x, y, z) < R - 0.26 && (x / 2 + y / 2 + z / 2) % 3 == 0;
                   }}});
    ASSERT_TRUE(v.objects[0].hasSolidGrid);
    ASSERT_FALSE(v.objects[0].boundaryShared);
    SliceStream stream(v);
    std::vector<Slice> slices;
    Slice s;
    while (stream.next(s))
        slices.push_back(s);
    checkAgainstBruteForce(v, stream.payloads(), slices);
}

TEST(SliceStream, SharedBoundaryWhereTheNearestSurfaceLiesAcrossAGap) {
    // A U of two prongs on a base; a higher-priority plug fills the gap and owns the prongs'
    // inner walls. A voxel in a prong near the base is nearest to the base's top inside the
    // gap: the straight path there leaves the U's solid, so tracks limited to the solid would
    // miss it. The U's boundary is shared, and its distances must still be exact.
    const glm::ivec3 dims(32, 30, 32);
    const glm::dvec3 voxel(0.05, 0.03, 0.02);
    const SurfaceVolume v =
        handMade(dims, voxel,
                 {{0,
                   [](int x, int y, int z) {
                       return (x < 12 || x >= 20 || z < 5) && x >= 2 && x < 30 && y >= 2 && y < 28;
                   }},
                  {1, [](int x, int, int z) { return x >= 11 && x < 21 && z >= 5; }}});
    ASSERT_TRUE(v.objects[0].boundaryShared);
    ASSERT_TRUE(v.objects[0].hasSolidGrid);
    const Oracle oracle(v);
    // Through the gap (√((2·0.05)² + (2·0.02)²) ≈ 0.108 mm), not to the outer wall (0.4 mm).
    EXPECT_LT(oracle.nearest(openvdb::Coord(10, 15, 6), 1), 0.11);
    SliceStream stream(v);
    checkPayloadTable(v, stream.payloads());
    std::vector<Slice> slices;
    Slice s;
    while (stream.next(s))
        slices.push_back(s);
    checkAgainstBruteForce(v, stream.payloads(), slices);
}

TEST(SliceStream, ReportsBrokenInputs) {
    SurfaceVolume v = run({object("ball", makeSphere({0.2, 0.2, 0.2}, 0.2, 2), 0, glm::vec4(1))});
    SliceStreamOptions o;
    o.zBegin = v.dims.z;
    EXPECT_THROW(SliceStream(v, o), InputError);
    o.zBegin = -1;
    EXPECT_THROW(SliceStream(v, o), InputError);
    o.zBegin = 3;
    o.zEnd = 3;
    EXPECT_THROW(SliceStream(v, o), InputError);
    // A surface voxel that no object owns.
    SurfaceVolume orphan = v;
    orphan.surface = v.surface->deepCopy();
    orphan.surface->tree().setValueOn(openvdb::Coord(v.dims.x - 1, v.dims.y - 1, v.dims.z - 1),
                                      true);
    EXPECT_THROW(SliceStream{orphan}, InputError);
    // A surface voxel outside the bounding box.
    SurfaceVolume outside = v;
    outside.surface = v.surface->deepCopy();
    outside.surface->tree().setValueOn(openvdb::Coord(0, 0, v.dims.z + 3), true);
    try {
        SliceStream stream(outside);
        ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("outside"), std::string::npos) << e.what();
    }
    // An owner ID that the object table lacks, met while streaming.
    SurfaceVolume unknownId = v;
    unknownId.object = v.object->deepCopy();
    unknownId.object->tree().setValueOn(openvdb::Coord(0, 0, 2), 99);
    SliceStream unknownStream(unknownId);
    Slice slice;
    EXPECT_TRUE(unknownStream.next(slice));
    EXPECT_TRUE(unknownStream.next(slice));
    try {
        unknownStream.next(slice);
        ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("99"), std::string::npos) << e.what();
    }
    // An object said to have a solid grid that is missing.
    SurfaceVolume noSolid = v;
    noSolid.objects[0].hasSolidGrid = true;
    EXPECT_THROW(SliceStream{noSolid}, InputError);
}

TEST(SliceStream, OutlivesTheVolumeItWasBuiltFrom) {
    // The stream holds its own references to the grids it reads while streaming, so the
    // caller may drop the volume (and its surface, color and alpha grids) once it is built.
    const std::vector<Slice> expected = streamAll(run(randomScene(5)));
    auto volume = std::make_unique<SurfaceVolume>(run(randomScene(5)));
    SliceStream stream(*volume);
    volume.reset();
    Slice s;
    size_t z = 0;
    while (stream.next(s)) {
        ASSERT_LT(z, expected.size());
        EXPECT_TRUE(sameBytes(s, expected[z])) << z;
        ++z;
    }
    EXPECT_EQ(z, expected.size());
}

namespace {

// Adds the five tone grids to a volume: on every surface voxel, values derived from its colour
// and alpha (so a transferred tone can be checked against the transferred RGBA).
void addTones(SurfaceVolume& v) {
    for (size_t c = 0; c < 5; ++c) {
        v.tone[c] = openvdb::FloatGrid::create(0.0f);
        v.tone[c]->setName(kToneGridNames[c]);
        v.tone[c]->setTransform(v.transform);
    }
    for (auto it = v.surface->cbeginValueOn(); it; ++it) {
        const openvdb::Coord q = it.getCoord();
        const openvdb::Vec3s rgb = v.color->tree().getValue(q);
        const float a = v.alpha->tree().getValue(q);
        const float values[5] = {rgb.x(), rgb.y(), rgb.z(), 1.0f - rgb.x(), a};
        for (size_t c = 0; c < 5; ++c)
            v.tone[c]->tree().setValueOn(q, values[c]);
    }
}

std::string tempVdb(const std::string& name) {
    return (std::filesystem::temp_directory_path() /
            ("metamer_slab_" + std::to_string(::getpid()) + "_" + name + ".vdb"))
        .string();
}

} // namespace

TEST(SliceStream, FromAFileEqualsFromMemory) {
    // Reading grid by grid gives the same payload table and the same slices as the volume in
    // memory.
    for (uint32_t seed : {2u, 4u, 7u}) {
        SCOPED_TRACE("seed " + std::to_string(seed));
        SurfaceVolume v = run(randomScene(seed));
        if (seed == 4) addTones(v);
        const std::string path = tempVdb(std::to_string(seed));
        writeSurfaceVolume(path, v, "test");
        SliceStream memory(v);
        const std::vector<Slice> expected = streamAll(v);
        {
            SliceStream file(path);
            const PayloadTable &a = memory.payloads(), &b = file.payloads();
            ASSERT_EQ(a.size(), b.size());
            EXPECT_EQ(a.voxel, b.voxel);
            EXPECT_EQ(a.object, b.object);
            EXPECT_EQ(a.rgba, b.rgba);
            EXPECT_EQ(a.tone, b.tone);
            EXPECT_EQ(file.volume().hasTone(), v.hasTone());
            EXPECT_EQ(file.volume().dims, v.dims);
            Slice s;
            size_t z = 0;
            while (file.next(s)) {
                ASSERT_LT(z, expected.size());
                EXPECT_TRUE(sameBytes(s, expected[z])) << "slice " << z;
                ++z;
            }
            EXPECT_EQ(z, expected.size());
        }
        std::filesystem::remove(path);
    }
}

TEST(SliceStream, TonesTravelWithTheirPayload) {
    SurfaceVolume v = run(randomScene(3));
    addTones(v);
    SliceStream stream(v);
    const PayloadTable& t = stream.payloads();
    ASSERT_EQ(t.tone.size(), t.size());
    for (size_t i = 0; i < t.size(); ++i)
        for (size_t c = 0; c < 5; ++c)
            ASSERT_EQ(t.tone[i][c], v.tone[c]->tree().getValue(t.voxel[i])) << i << " " << c;
}

TEST(SliceStream, HoldsNoGridAndLessThanTheGrids) {
    // The stream's own memory follows the surface: far less than the grids it was built from.
    const SurfaceVolume v = run(randomScene(6));
    SliceStream stream(v);
    uint64_t grids =
        v.object->memUsage() + v.surface->memUsage() + v.color->memUsage() + v.alpha->memUsage();
    for (const auto& g : v.solids)
        grids += g->memUsage();
    EXPECT_GT(stream.memoryBytes(), 0u);
    EXPECT_LT(stream.memoryBytes(), grids);
    EXPECT_EQ(stream.volume().object->activeVoxelCount(), 0u);
    EXPECT_EQ(stream.volume().color->activeVoxelCount(), 0u);
}

TEST(SliceStream, CompactVolumeGivesTheGridsValues) {
    // metamer print voxelizes with compact: the same surface, the colour and alpha kept by
    // leaf and the owners as column runs instead of as grids. Oracle: the grids of the
    // ordinary voxelization, voxel by voxel, with colours that vary per vertex so that every
    // surface voxel has its own.
    for (uint32_t seed : {1u, 2u, 3u, 4u}) {
        SCOPED_TRACE("seed " + std::to_string(seed));
        std::vector<VoxelizeObject> objects = randomScene(seed);
        std::mt19937 rng(seed);
        std::uniform_real_distribution<float> u(0.0f, 1.0f);
        for (VoxelizeObject& o : objects) {
            o.rgba.reset();
            o.mesh.vertexColors.resize(o.mesh.positions.size());
            for (glm::vec4& c : o.mesh.vertexColors)
                c = {u(rng), u(rng), u(rng), u(rng)};
        }
        VoxelizeSettings settings;
        settings.voxelSize = kVoxel;
        TextureSampler textures;
        std::vector<VoxelizeObject> copy = objects;
        const SurfaceVolume grids = voxelize(objects, settings, textures);
        settings.compact = true;
        const SurfaceVolume compact = voxelize(copy, settings, textures);
        ASSERT_TRUE(compact.surfaceRgba);
        EXPECT_EQ(compact.color->activeVoxelCount(), 0u);
        EXPECT_EQ(compact.alpha->activeVoxelCount(), 0u);
        EXPECT_EQ(compact.object->activeVoxelCount(), 0u);
        ASSERT_TRUE(compact.ownerRuns);
        EXPECT_EQ(compact.surfaceRgba->values.size(), grids.surface->activeVoxelCount());
        // Every voxel of the box (and one layer around it): an entry exactly on the surface
        // voxels, holding the grids' floats.
        size_t hint = 0, found = 0;
        for (int32_t z = -1; z <= grids.dims.z; ++z)
            for (int32_t y = -1; y <= grids.dims.y; ++y)
                for (int32_t x = -1; x <= grids.dims.x; ++x) {
                    const openvdb::Coord c(x, y, z);
                    if (x >= 0 && y >= 0 && x < grids.dims.x && y < grids.dims.y) {
                        ASSERT_EQ(compact.ownerRuns->at(x, y, z), grids.object->tree().getValue(c))
                            << c;
                    }
                    const glm::vec4* v = compact.surfaceRgba->find(c, hint);
                    ASSERT_EQ(v != nullptr, grids.surface->tree().isValueOn(c)) << c;
                    if (!v) continue;
                    ++found;
                    const openvdb::Vec3s rgb = grids.color->tree().getValue(c);
                    ASSERT_EQ(*v,
                              glm::vec4(rgb.x(), rgb.y(), rgb.z(), grids.alpha->tree().getValue(c)))
                        << c;
                }
        EXPECT_EQ(found, compact.surfaceRgba->values.size());
        EXPECT_GT(found, 1000u);
        // The stream gives the same payload table and the same slices.
        SliceStream a(grids), b(compact);
        EXPECT_EQ(a.payloads().voxel, b.payloads().voxel);
        EXPECT_EQ(a.payloads().rgba, b.payloads().rgba);
        const std::vector<Slice> sa = streamAll(grids), sb = streamAll(compact);
        ASSERT_EQ(sa.size(), sb.size());
        for (size_t z = 0; z < sa.size(); ++z)
            EXPECT_TRUE(sameBytes(sa[z], sb[z])) << z;
        // Such a volume has no colour grid to write.
        EXPECT_THROW(writeSurfaceVolume(tempVdb("compact"), compact, "test"), Error);
        EXPECT_FALSE(std::filesystem::exists(tempVdb("compact")));
    }
}

// metamer print streams every object in bands; an object whose deep voxels need their exact
// nearest surface voxel gets the band's frontier (voxelizeSlices). A stream over a window of
// slices and its frontier gives the whole stream's slices: the same owners, the same distances
// bit for bit and the same nearest surface voxels, at every depth (no cap).
TEST(SliceStream, AWindowWithItsFrontierGivesTheWholeStreamsSlices) {
    for (uint32_t seed : {2u, 3u, 5u}) {
        SCOPED_TRACE("seed " + std::to_string(seed));
        std::vector<VoxelizeObject> objects = randomScene(seed);
        VoxelizeSettings settings;
        settings.voxelSize = kVoxel;
        TextureSampler textures;
        std::vector<VoxelizeObject> copy = objects;
        const SurfaceVolume whole = voxelize(copy, settings, textures);
        SliceStream full(whole);
        std::vector<Slice> expected;
        for (Slice s; full.next(s);)
            expected.push_back(s);
        const auto prelude = prepareVoxelization(objects, settings, textures);
        const int32_t D = whole.dims.z;
        SliceFrontier frontier(std::vector<char>(objects.size(), 1));
        uint64_t beyond = 0;
        for (const auto& [z0, z1] : {std::pair<int32_t, int32_t>{0, D / 4},
                                     {D / 4, D / 2},
                                     {D / 2, D / 2 + 3},
                                     {D / 2 + 3, D}}) {
            frontier.nextZ0 = z1;
            const SurfaceVolume part = voxelizeSlices(*prelude, z0, z1, {}, &frontier);
            beyond += frontier.lastVoxels;
            SliceStreamOptions range;
            range.zBegin = z0;
            range.zEnd = z1;
            SliceStream stream(part, range);
            const PayloadTable& table = stream.payloads();
            const PayloadTable& wholeTable = full.payloads();
            int32_t z = z0;
            for (Slice s; stream.next(s); ++z) {
                const Slice& e = expected[size_t(z)];
                ASSERT_EQ(s.z, e.z);
                uint64_t differ = 0;
                for (size_t i = 0; i < s.object.size(); ++i) {
                    const bool samePayload =
                        s.payload[i] == kNoPayload
                            ? e.payload[i] == kNoPayload
                            : e.payload[i] != kNoPayload &&
                                  table.voxel[s.payload[i]] == wholeTable.voxel[e.payload[i]];
                    differ += s.object[i] != e.object[i] || !samePayload ||
                              std::memcmp(&s.distance[i], &e.distance[i], 4) != 0;
                }
                EXPECT_EQ(differ, 0u) << "slice " << z;
            }
            EXPECT_EQ(z, z1);
        }
        EXPECT_GT(beyond, 0u);
    }
}
