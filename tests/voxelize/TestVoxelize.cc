// Oracles for the voxelizer: analytic solids, brute-force surface definition, OpenVDB's
// meshToVolume sign, analytic colours, determinism across thread counts.
#include "VoxelizeTestUtil.h"

#include <metamer/core/Error.h>
#include <metamer/io/MeshReader.h>
#include <metamer/io/TextureSampler.h>
#include <metamer/voxelize/Voxelize.h>

#include <OpenImageIO/imageio.h>
#include <openvdb/io/File.h>
#include <openvdb/tools/MeshToVolume.h>
#include <tbb/global_control.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <tuple>

using namespace metamer;
using namespace metamer::test;

namespace {

VoxelizeObject object(const std::string& name, MeshPart mesh, int priority = 0) {
    VoxelizeObject o;
    o.name = name;
    o.source = name;
    o.priority = priority;
    o.mesh = std::move(mesh);
    return o;
}

SurfaceVolume run(std::vector<VoxelizeObject> objects, glm::dvec3 voxel) {
    VoxelizeSettings s;
    s.voxelSize = voxel;
    TextureSampler textures;
    return voxelize(objects, s, textures);
}

glm::dvec3 centre(const SurfaceVolume& v, const openvdb::Coord& c) {
    return v.originMm + (glm::dvec3(c.x(), c.y(), c.z()) + 0.5) * v.voxelSize;
}

const glm::dvec3 kVoxel(0.0423, 0.0847, 0.027);

/// The point of the box [lo, hi] surface nearest to a point inside it: the coordinate with the
/// smallest distance to its face is pushed onto that face.
glm::dvec3 nearestPointOnBox(const glm::dvec3& p, const glm::dvec3& lo, const glm::dvec3& hi) {
    glm::dvec3 q = p;
    double best = 1e9;
    int axis = 0;
    bool high = false;
    for (int a = 0; a < 3; ++a) {
        if (p[a] - lo[a] < best) {
            best = p[a] - lo[a];
            axis = a;
            high = false;
        }
        if (hi[a] - p[a] < best) {
            best = hi[a] - p[a];
            axis = a;
            high = true;
        }
    }
    q[axis] = high ? hi[axis] : lo[axis];
    return q;
}

/// Voxels outside OpenVDB's one-voxel band (compared) and those whose meshToSignedDistanceField
/// sign agrees with v's ownership (agree). OpenVDB works in our index space: voxel centres at
/// integer coordinates.
std::pair<uint64_t, uint64_t> agreementWithMeshToVolume(const MeshPart& m, const SurfaceVolume& v) {
    std::vector<openvdb::Vec3s> points;
    for (const auto& p : m.positions) {
        const glm::dvec3 q = (p - v.originMm) / v.voxelSize - 0.5;
        points.emplace_back(float(q.x), float(q.y), float(q.z));
    }
    std::vector<openvdb::Vec3I> tris;
    for (const auto& t : m.triangles)
        tris.emplace_back(t[0], t[1], t[2]);
    const auto xform = openvdb::math::Transform::createLinearTransform(1.0);
    const auto sdf = openvdb::tools::meshToSignedDistanceField<openvdb::FloatGrid>(
        *xform, points, tris, {}, /*exBandWidth=*/3.0f, /*inBandWidth=*/3.0f);
    uint64_t compared = 0, agree = 0;
    const auto acc = sdf->getConstAccessor();
    for (int k = 0; k < v.dims.z; ++k)
        for (int j = 0; j < v.dims.y; ++j)
            for (int i = 0; i < v.dims.x; ++i) {
                const openvdb::Coord q(i, j, k);
                const float d = acc.getValue(q);
                if (std::abs(d) < 1.0f) continue; // the one-voxel band
                ++compared;
                agree += (d < 0) == (v.object->tree().getValue(q) != 0);
            }
    return {compared, agree};
}

/// Gives o vertex colours that vary along axis (its coordinate in the channel given).
void colourAlong(VoxelizeObject& o, glm::vec4 base, int axis, int channel) {
    o.mesh.vertexColors.assign(o.mesh.positions.size(), base);
    for (size_t i = 0; i < o.mesh.positions.size(); ++i)
        o.mesh.vertexColors[i][channel] = float(o.mesh.positions[i][axis]);
}

/// A box shell of one colour with a sphere inside whose colour varies along z.
std::vector<VoxelizeObject> shellAndCore() {
    std::vector<VoxelizeObject> objects = {object("shell", makeBox({0, 0, 0}, {1, 1, 1})),
                                           object("core", makeSphere({0.5, 0.45, 0.55}, 0.3, 3))};
    objects[0].rgba = glm::vec4(0.2f, 0.4f, 0.6f, 0.5f);
    colourAlong(objects[1], glm::vec4(0.9f, 0.1f, 0.3f, 1), 2, 1);
    return objects;
}

} // namespace

TEST(Voxelize, BoxOwnsExactlyTheVoxelCentresInside) {
    const glm::dvec3 lo(0.013, 0.027, 0.0041), hi(1.2345, 2.0101, 0.9009);
    const SurfaceVolume v = run({object("box", makeBox(lo, hi))}, kVoxel);
    ASSERT_EQ(v.objects.size(), 1u);
    uint64_t expected = 0;
    for (int k = 0; k < v.dims.z; ++k)
        for (int j = 0; j < v.dims.y; ++j)
            for (int i = 0; i < v.dims.x; ++i) {
                const glm::dvec3 p = centre(v, openvdb::Coord(i, j, k));
                const bool inside = p.x > lo.x && p.x < hi.x && p.y > lo.y && p.y < hi.y &&
                                    p.z > lo.z && p.z < hi.z;
                expected += inside;
                ASSERT_EQ(v.object->tree().getValue(openvdb::Coord(i, j, k)), inside ? 1 : 0)
                    << i << " " << j << " " << k;
            }
    EXPECT_EQ(v.objects[0].ownedVoxels, expected);
    EXPECT_EQ(uint64_t(v.object->activeVoxelCount()), expected);
    // The interior is stored as tiles, not voxels.
    EXPECT_GT(v.object->tree().activeTileCount(), 0u);
}

TEST(Voxelize, SurfaceIsOwnedVoxelsWithAFaceNeighbourOutside) {
    const SurfaceVolume v = run({object("sphere", makeSphere({1, 1, 1}, 0.8, 4))}, kVoxel);
    const auto& obj = v.object->tree();
    uint64_t expected = 0;
    for (auto it = v.object->cbeginValueOn(); it; ++it) {
        openvdb::CoordBBox box;
        it.getBoundingBox(box);
        for (auto c = box.begin(); c; ++c) {
            const openvdb::Coord q = *c;
            bool surface = false;
            for (int a = 0; a < 3; ++a)
                for (int s = -1; s <= 1; s += 2) {
                    openvdb::Coord n = q;
                    n[a] += s;
                    surface = surface || obj.getValue(n) == 0;
                }
            expected += surface;
            ASSERT_EQ(v.surface->tree().isValueOn(q), surface) << q;
        }
    }
    EXPECT_EQ(uint64_t(v.surface->activeVoxelCount()), expected);
    EXPECT_EQ(v.objects[0].surfaceVoxels, expected);
    EXPECT_EQ(v.color->activeVoxelCount(), v.surface->activeVoxelCount());
    EXPECT_EQ(v.alpha->activeVoxelCount(), v.surface->activeVoxelCount());
}

TEST(Voxelize, SphereMatchesAnalyticInsideAwayFromTheFacets) {
    const glm::dvec3 c(0.61, 0.52, 0.47);
    const double r = 0.45;
    const SurfaceVolume v = run({object("sphere", makeSphere(c, r, 5))}, kVoxel);
    // An icosphere of level 5 lies between r·cos(edge angle) and r: within 0.1 % of r.
    for (int k = 0; k < v.dims.z; ++k)
        for (int j = 0; j < v.dims.y; ++j)
            for (int i = 0; i < v.dims.x; ++i) {
                const double d = glm::length(centre(v, openvdb::Coord(i, j, k)) - c);
                if (std::abs(d - r) < 0.002 * r) continue;
                ASSERT_EQ(v.object->tree().getValue(openvdb::Coord(i, j, k)), d < r ? 1 : 0);
            }
}

TEST(Voxelize, AgreesWithOpenVdbMeshToVolumeSign) {
    // A lumpy, non-convex closed mesh: a sphere with radial bumps, plus a second sphere that
    // intersects it (self-intersecting union in one mesh).
    MeshPart m = makeSphere({1, 1, 1}, 0.7, 5);
    for (auto& p : m.positions) {
        const glm::dvec3 d = p - glm::dvec3(1, 1, 1);
        p = glm::dvec3(1, 1, 1) + d * (1.0 + 0.25 * std::sin(7 * d.x) * std::cos(5 * d.y));
    }
    MeshPart s = makeSphere({1.5, 1.2, 1.4}, 0.4, 4);
    const unsigned base = unsigned(m.positions.size());
    m.positions.insert(m.positions.end(), s.positions.begin(), s.positions.end());
    for (auto t : s.triangles)
        m.triangles.push_back(t + glm::uvec3(base));
    const glm::dvec3 voxel(0.02, 0.03, 0.015);
    const SurfaceVolume v = run({object("lumpy", m)}, voxel);

    const auto [compared, agree] = agreementWithMeshToVolume(m, v);
    ASSERT_GT(compared, 100000u);
    EXPECT_GE(double(agree) / double(compared), 0.999) << agree << " of " << compared;
}

TEST(Voxelize, NestedObjectWinsByDefaultAndTheShellKeepsItsSolid) {
    const glm::dvec3 lo(0.0, 0.0, 0.0), hi(1.0, 1.0, 1.0);
    const SurfaceVolume v =
        run({object("shell", makeBox(lo, hi)), object("core", makeSphere({0.5, 0.5, 0.5}, 0.3, 4))},
            glm::dvec3(0.02, 0.025, 0.015));
    ASSERT_EQ(v.objects.size(), 2u);
    EXPECT_TRUE(v.objects[0].hasSolidGrid); // the shell loses voxels to the core
    EXPECT_FALSE(v.objects[1].hasSolidGrid);
    ASSERT_EQ(v.solids.size(), 1u);
    EXPECT_EQ(v.solids[0]->getName(), "solid.1");
    const openvdb::Coord middle =
        v.transform->worldToIndexCellCentered(openvdb::Vec3d(0.5, 0.5, 0.5));
    EXPECT_EQ(v.object->tree().getValue(middle), 2);
    EXPECT_TRUE(v.solids[0]->tree().getValue(middle));
    // The shell's surface is its outside only: no shell surface voxel touches the core.
    for (auto it = v.surface->cbeginValueOn(); it; ++it) {
        const openvdb::Coord q = it.getCoord();
        if (v.object->tree().getValue(q) != 1) continue;
        const glm::dvec3 p = centre(v, q);
        EXPECT_TRUE(p.x < 0.03 || p.x > 0.97 || p.y < 0.03 || p.y > 0.97 || p.z < 0.03 ||
                    p.z > 0.97)
            << q;
    }
    // Solid of the shell = its owned voxels plus the core's.
    EXPECT_EQ(uint64_t(v.solids[0]->activeVoxelCount()),
              v.objects[0].ownedVoxels + v.objects[1].ownedVoxels);
    // A given priority overrides the default.
    const SurfaceVolume w = run({object("shell", makeBox(lo, hi), /*priority=*/5),
                                 object("core", makeSphere({0.5, 0.5, 0.5}, 0.3, 4))},
                                glm::dvec3(0.02, 0.025, 0.015));
    EXPECT_EQ(w.object->tree().getValue(middle), 1);
    EXPECT_EQ(w.objects[1].ownedVoxels, 0u);
}

TEST(Voxelize, VertexColoursAreThoseOfTheNearestSurfacePoint) {
    // Colour linear in position: barycentric interpolation reproduces it exactly on every face,
    // so a surface voxel's colour must equal f(nearest point of the box).
    const glm::dvec3 lo(0.05, 0.07, 0.03), hi(0.95, 0.81, 0.66);
    MeshPart box = makeBox(lo, hi);
    auto f = [&](const glm::dvec3& p) {
        return glm::vec4(glm::vec3((p - lo) / (hi - lo)), float(0.2 + 0.5 * (p.x - lo.x)));
    };
    for (const auto& p : box.positions)
        box.vertexColors.push_back(f(p));
    const SurfaceVolume v = run({object("box", box)}, kVoxel);
    ASSERT_GT(v.surface->activeVoxelCount(), 1000u);
    for (auto it = v.color->cbeginValueOn(); it; ++it) {
        const glm::dvec3 p = centre(v, it.getCoord());
        const glm::dvec3 q = nearestPointOnBox(p, lo, hi);
        const glm::vec4 expected = f(q);
        const openvdb::Vec3s c = *it;
        ASSERT_NEAR(c.x(), expected.r, 1e-5);
        ASSERT_NEAR(c.y(), expected.g, 1e-5);
        ASSERT_NEAR(c.z(), expected.b, 1e-5);
        ASSERT_NEAR(v.alpha->tree().getValue(it.getCoord()), expected.a, 1e-5);
    }
}

TEST(Voxelize, OverridesReplaceTheMeshColours) {
    VoxelizeObject o = object("box", makeBox({0, 0, 0}, {0.5, 0.5, 0.5}));
    o.rgba = glm::vec4(0.1f, 0.2f, 0.3f, 0.9f);
    o.alpha = 0.25f;
    const SurfaceVolume v = run({o}, kVoxel);
    for (auto it = v.color->cbeginValueOn(); it; ++it) {
        ASSERT_EQ(*it, openvdb::Vec3s(0.1f, 0.2f, 0.3f));
        ASSERT_EQ(v.alpha->tree().getValue(it.getCoord()), 0.25f);
    }
}

TEST(Voxelize, AHoleIsClosedAndGivesTheClosedResult) {
    const glm::dvec3 lo(0.011, 0.023, 0.017), hi(0.51, 0.43, 0.37);
    MeshPart open = makeBox(lo, hi);
    open.triangles.erase(open.triangles.begin() + 2, open.triangles.begin() + 4); // a side face
    const SurfaceVolume a = run({object("closed", makeBox(lo, hi))}, kVoxel);
    const SurfaceVolume b = run({object("open", open)}, kVoxel);
    EXPECT_EQ(a.objects[0].ownedVoxels, b.objects[0].ownedVoxels);
    EXPECT_EQ(a.objects[0].surfaceVoxels, b.objects[0].surfaceVoxels);
}

TEST(Voxelize, RefusesWorkBeyondTheMemoryLimitAndSaysWhatWouldFit) {
    std::vector<VoxelizeObject> objects{object("box", makeBox({0, 0, 0}, {100, 100, 100}))};
    VoxelizeSettings s;
    s.memoryLimitBytes = 100u << 20;
    try {
        planVoxelization(objects, s);
        FAIL() << "expected a refusal";
    } catch (const MemoryLimitError& e) {
        // The library names no option; the voxel it offers does fit.
        EXPECT_EQ(std::string(e.what()).find("--"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("would fit"), std::string::npos) << e.what();
        VoxelizeSettings fits = s;
        fits.voxelSize = e.voxel;
        EXPECT_NO_THROW(planVoxelization(objects, fits));
    }
}

TEST(Voxelize, SameBytesForOneAndTwoThreads) {
    const auto dir = std::filesystem::temp_directory_path() / "metamer-test-threads";
    std::filesystem::create_directories(dir);
    std::string bytes[2];
    for (int t = 1; t <= 2; ++t) {
        const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(t));
        MeshPart m = makeSphere({0.5, 0.5, 0.5}, 0.45, 4);
        for (const auto& p : m.positions)
            m.vertexColors.push_back(glm::vec4(glm::vec3(p), 1.0f));
        const SurfaceVolume v =
            run({object("a", m), object("b", makeBox({0.2, 0.2, 0.2}, {0.4, 0.4, 0.9}))}, kVoxel);
        const std::string path = (dir / ("t" + std::to_string(t) + ".vdb")).string();
        writeSurfaceVolume(path, v, "test");
        std::ifstream in(path, std::ios::binary);
        bytes[t - 1].assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    ASSERT_GT(bytes[0].size(), 1000u);
    EXPECT_TRUE(bytes[0] == bytes[1]);
    std::filesystem::remove_all(dir);
}

TEST(SurfaceVolume, RoundTripsThroughAFile) {
    const SurfaceVolume v = run({object("shell", makeBox({0, 0, 0}, {0.6, 0.6, 0.6})),
                                 object("core", makeSphere({0.3, 0.3, 0.3}, 0.2, 3))},
                                kVoxel);
    const auto path = std::filesystem::temp_directory_path() / "metamer-roundtrip.vdb";
    writeSurfaceVolume(path.string(), v, "metamer voxelize test");
    const SurfaceVolume r = readSurfaceVolume(path.string());
    EXPECT_EQ(r.dims, v.dims);
    EXPECT_EQ(r.voxelSize, v.voxelSize);
    ASSERT_EQ(r.objects.size(), 2u);
    EXPECT_EQ(r.objects[1].name, "core");
    EXPECT_EQ(r.objects[0].ownedVoxels, v.objects[0].ownedVoxels);
    EXPECT_EQ(r.object->activeVoxelCount(), v.object->activeVoxelCount());
    EXPECT_EQ(r.surface->activeVoxelCount(), v.surface->activeVoxelCount());
    ASSERT_EQ(r.solids.size(), 1u);
    EXPECT_EQ(r.solids[0]->activeVoxelCount(), v.solids[0]->activeVoxelCount());
    // Voxel centre (0,0,0) sits half a voxel inside the print's minimum corner.
    const openvdb::Vec3d w = r.transform->indexToWorld(openvdb::Vec3d(0, 0, 0));
    EXPECT_NEAR(w.x(), v.originMm.x + 0.5 * kVoxel.x, 1e-12);
    std::filesystem::remove(path);
}

TEST(SurfaceVolume, RefusesFilesThatAreNotSurfaceVolumes) {
    const auto path = std::filesystem::temp_directory_path() / "metamer-not-surface.vdb";
    openvdb::initialize();
    auto g = openvdb::FloatGrid::create();
    g->setName("density");
    openvdb::io::File(path.string()).write({g});
    EXPECT_THROW(readSurfaceVolume(path.string()), InputError);
    std::ofstream(path.string()) << "garbage";
    EXPECT_THROW(readSurfaceVolume(path.string()), InputError);
    std::filesystem::remove(path);
}

TEST(Voxelize, FlagsObjectsWhoseSolidBoundaryIsOwnedByOthers) {
    // Nested strictly inside: the shell's boundary is all its own.
    const glm::dvec3 voxel(0.02, 0.025, 0.015);
    const SurfaceVolume nested = run({object("shell", makeBox({0, 0, 0}, {1, 1, 1})),
                                      object("core", makeSphere({0.5, 0.5, 0.5}, 0.3, 3))},
                                     voxel);
    EXPECT_FALSE(nested.objects[0].boundaryShared);
    EXPECT_FALSE(nested.objects[1].boundaryShared);
    // A rod (small box, wins by bounding box) piercing the shell's wall.
    const SurfaceVolume pierced = run({object("shell", makeBox({0, 0, 0}, {1, 1, 1})),
                                       object("rod", makeBox({0.4, 0.4, 0.5}, {0.6, 0.6, 1.3}))},
                                      voxel);
    EXPECT_TRUE(pierced.objects[0].boundaryShared);
    EXPECT_FALSE(pierced.objects[1].boundaryShared);
}

namespace {
/// A 16-bit RGBA PNG whose channels are linear in the texel centre coordinates, so that a
/// bilinear lookup returns the same linear function at any (u, v) inside the centre range.
void writeLinearTexture(const std::string& path, int w, int h) {
    std::vector<uint16_t> pixels(size_t(w) * h * 4);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double u = (x + 0.5) / w, t = (y + 0.5) / h; // t: from the top row
            const double rgba[4] = {u, t, 0.5, 0.2 + 0.6 * u};
            for (int c = 0; c < 4; ++c)
                pixels[(size_t(y) * w + x) * 4 + c] = uint16_t(std::lround(rgba[c] * 65535.0));
        }
    auto out = OIIO::ImageOutput::create(path);
    ASSERT_TRUE(out);
    OIIO::ImageSpec spec(w, h, 4, OIIO::TypeDesc::UINT16);
    spec.attribute("oiio:UnassociatedAlpha", 1);
    ASSERT_TRUE(out->open(path, spec));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT16, pixels.data()));
    ASSERT_TRUE(out->close());
}
} // namespace

TEST(Voxelize, TextureColoursAreThoseOfTheNearestSurfacePoint) {
    const auto dir = std::filesystem::temp_directory_path() / "metamer-test-texture";
    std::filesystem::create_directories(dir);
    const std::string png = (dir / "linear.png").string();
    const int W = 64, H = 32;
    writeLinearTexture(png, W, H);
    const glm::dvec3 lo(0.03, 0.05, 0.02), hi(0.83, 0.71, 0.56);
    MeshPart box = makeBox(lo, hi);
    // u, v linear in x, y over the whole box and inside the texel-centre range, so every face
    // interpolates them exactly. OBJ convention: v = 0 is the bottom row.
    auto uvOf = [&](const glm::dvec3& p) {
        return glm::dvec2(0.1 + 0.8 * (p.x - lo.x) / (hi.x - lo.x),
                          0.1 + 0.8 * (p.y - lo.y) / (hi.y - lo.y));
    };
    for (const auto& t : box.triangles)
        for (int k = 0; k < 3; ++k)
            box.cornerTexcoords.push_back(glm::vec2(uvOf(box.positions[t[k]])));
    box.materials.push_back({"linear", glm::vec4(1.0f), /*texture=*/0});
    box.textures.push_back({png, TextureWrap::ClampToEdge, TextureWrap::ClampToEdge, false});
    box.faceMaterial.assign(box.triangles.size(), 0);
    const SurfaceVolume v = run({object("textured", box)}, kVoxel);
    ASSERT_GT(v.color->activeVoxelCount(), 1000u);
    double worst = 0;
    for (auto it = v.color->cbeginValueOn(); it; ++it) {
        const glm::dvec3 p = centre(v, it.getCoord());
        const glm::dvec3 q = nearestPointOnBox(p, lo, hi);
        const glm::dvec2 uv = uvOf(q);
        const double expected[4] = {uv.x, 1.0 - uv.y, 0.5, 0.2 + 0.6 * uv.x};
        const openvdb::Vec3s c = *it;
        const double got[4] = {c.x(), c.y(), c.z(), v.alpha->tree().getValue(it.getCoord())};
        for (int k = 0; k < 4; ++k)
            worst = std::max(worst, std::abs(got[k] - expected[k]));
    }
    // 16-bit texels: the only error is quantisation (and float arithmetic).
    EXPECT_LT(worst, 2e-4);
    std::filesystem::remove_all(dir);
}

TEST(Voxelize, AgreesWithMeshToVolumeOnARealClosedMesh) {
    // Keenan Crane's Spot (public domain, tests/data/meshes/textured/spot): a real, closed,
    // textured mesh.
    const std::string path =
        std::string(METAMER_TEST_DATA) + "/meshes/textured/spot/spot_triangulated.obj";
    if (!std::filesystem::exists(path)) GTEST_SKIP() << path;
    std::vector<MeshPart> parts = readMesh(path);
    ASSERT_EQ(parts.size(), 1u);
    MeshPart m = parts[0];
    for (auto& p : m.positions)
        p *= 20.0; // about 20 mm long
    const glm::dvec3 voxel(0.05, 0.08, 0.04);
    const SurfaceVolume v = run({object("spot", m)}, voxel);
    const auto [compared, agree] = agreementWithMeshToVolume(m, v);
    ASSERT_GT(compared, 500000u);
    EXPECT_GE(double(agree) / double(compared), 0.999) << agree << " of " << compared;
}

// voxelizeSlices(z0, z1, include) is voxelize() clipped: the same surface voxels with the same
// colours, the same owners and solids, in the window and for the chosen objects only; nothing
// elsewhere; the whole print's object table.
TEST(Voxelize, SlicesOfAVoxelizationAreTheWholeOneClipped) {
    std::vector<VoxelizeObject> objects = shellAndCore();
    VoxelizeSettings settings;
    settings.voxelSize = glm::dvec3(0.02, 0.025, 0.015);
    TextureSampler textures;
    std::vector<VoxelizeObject> copy = objects;
    const SurfaceVolume whole = voxelize(copy, settings, textures);
    const auto prelude = prepareVoxelization(objects, settings, textures);
    ASSERT_EQ(prelude->objects().size(), 2u);
    const int32_t D = whole.dims.z;
    for (size_t o = 0; o < 2; ++o) {
        EXPECT_EQ(prelude->objects()[o].surfaceVoxels, whole.objects[o].surfaceVoxels);
        EXPECT_EQ(prelude->objects()[o].ownedVoxels, whole.objects[o].ownedVoxels);
        EXPECT_EQ(prelude->objects()[o].hasSolidGrid, whole.objects[o].hasSolidGrid);
        EXPECT_EQ(prelude->objects()[o].boundaryShared, whole.objects[o].boundaryShared);
    }
    const struct {
        int32_t z0, z1;
        std::vector<char> include;
    } windows[] = {{0, D, {}},       {-5, 17, {}},        {20, 41, {1, 1}},
                   {23, 47, {0, 1}}, {31, D + 9, {1, 0}}, {D / 2, D / 2 + 1, {}}};
    for (const auto& w : windows) {
        const SurfaceVolume part = voxelizeSlices(*prelude, w.z0, w.z1, w.include);
        auto wanted = [&](const openvdb::Coord& q, int32_t id) {
            return q.z() >= w.z0 && q.z() < w.z1 && id > 0 &&
                   (w.include.empty() || w.include[size_t(id - 1)]);
        };
        uint64_t expected = 0, matched = 0;
        const auto color = part.color->getConstAccessor();
        const auto alpha = part.alpha->getConstAccessor();
        const auto owner = part.object->getConstAccessor();
        for (auto it = whole.surface->cbeginValueOn(); it; ++it) {
            const openvdb::Coord q = it.getCoord();
            if (!wanted(q, whole.object->tree().getValue(q))) continue;
            ++expected;
            matched += part.surface->tree().isValueOn(q) &&
                       color.getValue(q) == whole.color->tree().getValue(q) &&
                       alpha.getValue(q) == whole.alpha->tree().getValue(q) &&
                       owner.getValue(q) == whole.object->tree().getValue(q);
        }
        EXPECT_GT(expected, 0u) << w.z0 << ":" << w.z1;
        EXPECT_EQ(matched, expected) << w.z0 << ":" << w.z1;
        EXPECT_EQ(uint64_t(part.surface->activeVoxelCount()), expected) << w.z0 << ":" << w.z1;
        // Owners and the shell's solid, voxel by voxel over the whole box.
        uint64_t ownerDiffs = 0, solidDiffs = 0;
        const auto solid = part.solids.at(0)->getConstAccessor();
        for (int32_t k = 0; k < D; ++k)
            for (int32_t j = 0; j < whole.dims.y; ++j)
                for (int32_t i = 0; i < whole.dims.x; ++i) {
                    const openvdb::Coord q(i, j, k);
                    const int32_t id = whole.object->tree().getValue(q);
                    ownerDiffs += owner.getValue(q) != (wanted(q, id) ? id : 0);
                    const bool inShell = whole.solids[0]->tree().getValue(q) && wanted(q, 1);
                    solidDiffs += solid.getValue(q) != inShell;
                }
        EXPECT_EQ(ownerDiffs, 0u) << w.z0 << ":" << w.z1;
        EXPECT_EQ(solidDiffs, 0u) << w.z0 << ":" << w.z1;
        ASSERT_EQ(part.objects.size(), 2u);
        EXPECT_EQ(part.objects[0].surfaceVoxels, whole.objects[0].surfaceVoxels);
        EXPECT_EQ(part.objects[1].boundaryShared, whole.objects[1].boundaryShared);
    }
}

namespace {

// A frontier adds, per column and covered object, the nearest surface voxel below the window
// and the nearest at or above its end — found here by brute force from the whole volume —
// with the whole volume's colours and owners, also where it remembers them from the windows
// before (which it must do for some).
void expectFrontierMatchesBruteForce(std::vector<VoxelizeObject> objects) {
    VoxelizeSettings settings;
    settings.voxelSize = glm::dvec3(0.02, 0.025, 0.015);
    TextureSampler textures;
    std::vector<VoxelizeObject> copy = objects;
    const SurfaceVolume whole = voxelize(copy, settings, textures);
    const auto prelude = prepareVoxelization(objects, settings, textures);
    const int32_t D = whole.dims.z;
    // Surface z per (column, object ID), ascending.
    std::map<std::tuple<int32_t, int32_t, int32_t>, std::vector<int32_t>> columns;
    for (auto it = whole.surface->cbeginValueOn(); it; ++it) {
        const openvdb::Coord q = it.getCoord();
        columns[{q.x(), q.y(), whole.object->tree().getValue(q)}].push_back(q.z());
    }
    for (auto& [key, zs] : columns)
        std::sort(zs.begin(), zs.end());
    const std::vector<char> include = {1, 1};
    for (const std::vector<char>& covered : {std::vector<char>{0, 1}, std::vector<char>{1, 1}}) {
        SliceFrontier frontier(covered);
        uint64_t remembered = 0;
        // Windows moving up the print as print's bands do (overlapping by 2 × 4 slices), and
        // one that jumps back, which what is remembered must not spoil.
        const std::pair<int32_t, int32_t> windows[] = {{0, 14},  {6, 26}, {18, 38},
                                                       {30, 50}, {42, D}, {10, 20}};
        for (size_t k = 0; k < std::size(windows); ++k) {
            const auto [z0, z1] = windows[k];
            frontier.nextZ0 = k + 1 < std::size(windows) ? windows[k + 1].first : INT32_MAX;
            const SurfaceVolume part = voxelizeSlices(*prelude, z0, z1, include, &frontier);
            remembered += frontier.lastRemembered;
            std::set<std::tuple<int32_t, int32_t, int32_t>> expected;
            for (const auto& [key, zs] : columns) {
                const auto [x, y, id] = key;
                if (!covered[size_t(id - 1)]) continue;
                const auto above = std::lower_bound(zs.begin(), zs.end(), z1);
                if (above != zs.end()) expected.insert({x, y, *above});
                const auto below = std::lower_bound(zs.begin(), zs.end(), z0);
                if (below != zs.begin()) expected.insert({x, y, *(below - 1)});
            }
            std::set<std::tuple<int32_t, int32_t, int32_t>> got;
            uint64_t differ = 0;
            for (auto it = part.surface->cbeginValueOn(); it; ++it) {
                const openvdb::Coord q = it.getCoord();
                differ += part.color->tree().getValue(q) != whole.color->tree().getValue(q) ||
                          part.alpha->tree().getValue(q) != whole.alpha->tree().getValue(q) ||
                          part.object->tree().getValue(q) != whole.object->tree().getValue(q);
                if (q.z() < z0 || q.z() >= z1) got.insert({q.x(), q.y(), q.z()});
            }
            EXPECT_FALSE(expected.empty()) << z0 << ":" << z1;
            EXPECT_TRUE(got == expected) << z0 << ":" << z1 << ": " << got.size() << " beyond, "
                                         << expected.size() << " expected";
            EXPECT_EQ(frontier.lastVoxels, uint64_t(expected.size()));
            EXPECT_EQ(differ, 0u) << z0 << ":" << z1;
            // Beyond the window the volume holds the frontier's voxels, nothing else of theirs.
            uint64_t strayOwners = 0;
            for (auto it = part.object->cbeginValueOn(); it; ++it) {
                const openvdb::Coord q = it.getCoord();
                if (q.z() >= z0 && q.z() < z1) continue;
                strayOwners += it.isVoxelValue() ? !got.count({q.x(), q.y(), q.z()}) : 1;
            }
            EXPECT_EQ(strayOwners, 0u) << z0 << ":" << z1;
        }
        EXPECT_GT(remembered, 0u) << "no window reused a remembered RGBA";
    }
}

} // namespace

// A shell with a core (every block meets every window), and two parts apart in z and in x, y
// (their blocks lie wholly below or above most windows: the frontier takes their voxels from
// what it remembers there without walking their columns).
TEST(Voxelize, AFrontierAddsEachColumnsNearestSurfaceVoxelsBeyondTheWindow) {
    {
        SCOPED_TRACE("shell and core");
        expectFrontierMatchesBruteForce(shellAndCore());
    }
    SCOPED_TRACE("two parts apart");
    std::vector<VoxelizeObject> parts = {object("low", makeSphere({0.25, 0.25, 0.2}, 0.18, 3)),
                                         object("high", makeSphere({0.75, 0.7, 0.8}, 0.18, 3))};
    colourAlong(parts[0], glm::vec4(0.3f, 0.6f, 0.1f, 0.8f), 0, 2);
    colourAlong(parts[1], glm::vec4(0.9f, 0.1f, 0.3f, 1), 2, 1);
    expectFrontierMatchesBruteForce(std::move(parts));
}
