// The bundled scenes (scenes/*/scene.json), end to end through the metamer binary: each one loads
// and voxelizes at a small print size, has the objects its meshes hold, and shows what its README
// line says — inner objects geometrically inside the outer ones, translucent where the scene
// makes them translucent, opaque inner parts to look at.
//
// The oracles are independent of the voxelizer: object counts come from the data's own READMEs
// (the shared data set's meshes README: 24 named meshes in the HuBMAP kidney, 14 in the heart),
// the α values are the numbers written in the scene files, and nesting is checked voxel by voxel
// against the outer object's solid grid (a voxel centre inside the inner solid lies inside the
// outer solid when the meshes nest, whatever the voxel size).
#include "../cli/CliTestUtil.h"

#include <metamer/io/SurfaceVolume.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace metamer {
namespace {

namespace fs = std::filesystem;
using test::CliResult;
using test::CliSandbox;

/// Every object whose name is `group` or starts with `group` + "/" (the parts of a glTF file).
bool inGroup(const std::string& name, const std::string& group) {
    return name == group || name.rfind(group + "/", 0) == 0;
}

/// Every object whose name starts with `inner` lies inside the solid of the object named `outer`
/// (voxel by voxel),
/// or, with boxOnly, inside its bounding box: for parts that sit in the cavity of a closed shell
/// (the kidney's pyramids in its capsule) rather than in its solid.
struct Nesting {
    std::string outer, inner;
    bool boxOnly = false;
};

/// Over the surface voxels of the objects in `group`: the least α lies in [minLo, minHi] and
/// the largest in [maxLo, maxHi].
struct AlphaRule {
    std::string group;
    float minLo, minHi, maxLo, maxHi;
};

AlphaRule constantAlpha(const std::string& group, float a) {
    return {group, a - 1e-6f, a + 1e-6f, a - 1e-6f, a + 1e-6f};
}

struct SceneExpectation {
    size_t objects;
    std::vector<Nesting> nesting;
    std::vector<AlphaRule> alpha;
};

constexpr size_t kKidneyParts = 24, kHeartParts = 14; // the data README's counts

/// What each bundled scene must hold. A scene folder without an entry here fails the test, so a
/// new scene cannot go unchecked.
const std::map<std::string, SceneExpectation>& expectations() {
    static const std::map<std::string, SceneExpectation> e = {
        {"default",
         {2, {{"spot", "blub"}}, {constantAlpha("spot", 0.25f), constantAlpha("blub", 1.0f)}}},
        {"alpha-gradient",
         {2,
          {{"spot", "blub"}},
          {{"spot", 0.0f, 0.05f, 0.95f, 1.0f}, constantAlpha("blub", 1.0f)}}},
        {"plane-cut",
         {1 + kHeartParts + kKidneyParts,
          {{"skin", "heart/"}, {"skin", "kidney/"}},
          {{"skin", 0.0f, 0.0f, 1.0f, 1.0f},
           constantAlpha("heart", 1.0f),
           constantAlpha("kidney", 1.0f)}}},
        {"noise", {1, {}, {constantAlpha("blub", 0.35f)}}},
        {"anatomy",
         {3 + kHeartParts + kKidneyParts,
          {{"torso", "pericardium"},
           {"torso", "renal_fascia"},
           {"torso", "heart/"},
           {"torso", "kidney/"},
           {"pericardium", "heart/"},
           {"renal_fascia", "kidney/"},
           // Pyramids, papillae and the renal column sit in the capsule's cavity. (The outer
           // cortex is left out: its surface lies on the capsule's, crossing it by a hair.)
           {"kidney/VH_M_kidney_capsule_R", "kidney/VH_M_renal_", /*boxOnly=*/true}},
          {constantAlpha("torso", 0.1f),
           constantAlpha("pericardium", 0.2f),
           constantAlpha("renal_fascia", 0.2f),
           {"heart", 0.3f, 0.32f, 1.0f, 1.0f},
           {"kidney", 0.15f - 1e-6f, 0.15f + 1e-6f, 1.0f, 1.0f}}}},
    };
    return e;
}

fs::path scenesDir() {
    return fs::path(METAMER_SOURCE_DIR) / "scenes";
}

std::vector<std::string> sceneNames() {
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(scenesDir()))
        if (entry.is_directory() && fs::exists(entry.path() / "scene.json"))
            names.push_back(entry.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

/// Calls f(ijk) for every voxel owned by object id (tiles expanded voxel by voxel).
template <typename F> void forOwnedVoxels(const SurfaceVolume& v, int32_t id, F&& f) {
    for (auto it = v.object->cbeginValueOn(); it; ++it) {
        if (*it != id) continue;
        if (it.isVoxelValue()) {
            f(it.getCoord());
            continue;
        }
        const openvdb::CoordBBox box = it.getBoundingBox();
        for (auto c = box.begin(); c; ++c)
            f(*c);
    }
}

const openvdb::BoolGrid* solidGrid(const SurfaceVolume& v, int32_t id) {
    const std::string name = "solid." + std::to_string(id);
    for (const auto& g : v.solids)
        if (g->getName() == name) return g.get();
    return nullptr;
}

/// Checks that every voxel of the objects in `inner` lies in the solid of `outer` (unless
/// boxOnly), and that their bounding box lies within the outer solid's.
void expectNested(const std::string& scene, const SurfaceVolume& v, const Nesting& n) {
    const ObjectInfo* outer = nullptr;
    for (const auto& o : v.objects)
        if (o.name == n.outer) outer = &o;
    ASSERT_NE(outer, nullptr) << scene << ": no object named " << n.outer;
    // An object with others inside it has part of its solid owned by them, so its solid grid is
    // stored; without one nothing can be inside it.
    const openvdb::BoolGrid* solid = solidGrid(v, outer->id);
    ASSERT_NE(solid, nullptr) << scene << ": " << n.outer << " has no solid grid, so nothing "
                              << "lies inside it";
    // The solid's box, not the owned voxels': where an inner part reaches the outer surface
    // (the cortex under the capsule) the inner part owns those voxels.
    const openvdb::CoordBBox outerBox = solid->evalActiveVoxelBoundingBox();
    const auto inside = solid->getConstAccessor();
    size_t innerObjects = 0;
    uint64_t innerVoxels = 0;
    for (const auto& o : v.objects) {
        if (o.id == outer->id || o.name.rfind(n.inner, 0) != 0) continue;
        ++innerObjects;
        uint64_t outside = 0, voxels = 0;
        openvdb::CoordBBox box;
        forOwnedVoxels(v, o.id, [&](const openvdb::Coord& c) {
            ++voxels;
            box.expand(c);
            if (!n.boxOnly && !inside.isValueOn(c)) ++outside;
        });
        innerVoxels += voxels;
        EXPECT_EQ(outside, 0u) << scene << ": " << outside << " of the " << voxels << " voxels of "
                               << o.name << " lie outside " << n.outer;
        if (voxels > 0) {
            EXPECT_TRUE(outerBox.isInside(box))
                << scene << ": the bounding box of " << o.name << " " << box
                << " is not inside that of " << n.outer << " " << outerBox;
        }
    }
    EXPECT_GT(innerObjects, 0u) << scene << ": no object " << n.inner;
    EXPECT_GT(innerVoxels, 0u) << scene << ": the objects " << n.inner << " own no voxels";
}

void expectAlpha(const std::string& scene, const SurfaceVolume& v, const AlphaRule& rule) {
    std::vector<bool> member(v.objects.size() + 1, false);
    for (const auto& o : v.objects)
        if (o.id >= 0 && size_t(o.id) < member.size()) member[o.id] = inGroup(o.name, rule.group);
    const auto owner = v.object->getConstAccessor();
    float lo = std::numeric_limits<float>::infinity(), hi = -lo;
    uint64_t count = 0;
    for (auto it = v.alpha->cbeginValueOn(); it; ++it) {
        const int32_t id = owner.getValue(it.getCoord());
        if (id <= 0 || size_t(id) >= member.size() || !member[id]) continue;
        lo = std::min(lo, *it);
        hi = std::max(hi, *it);
        ++count;
    }
    ASSERT_GT(count, 0u) << scene << ": " << rule.group << " has no surface voxels";
    EXPECT_TRUE(lo >= rule.minLo && lo <= rule.minHi)
        << scene << ": the least α of " << rule.group << " is " << lo << ", expected in ["
        << rule.minLo << ", " << rule.minHi << "]";
    EXPECT_TRUE(hi >= rule.maxLo && hi <= rule.maxHi)
        << scene << ": the largest α of " << rule.group << " is " << hi << ", expected in ["
        << rule.maxLo << ", " << rule.maxHi << "]";
}

/// Per-channel spread of the colours of one object's surface voxels: how far the largest and
/// smallest values of a channel lie apart.
struct ColorStats {
    uint64_t count = 0;
    uint64_t redder = 0, bluer = 0; ///< voxels with R > B + 0.2, with B > R + 0.2
    float spread = 0;               ///< largest (max - min) over the three channels
};

ColorStats colorStats(const SurfaceVolume& v, const std::string& name) {
    int32_t id = -1;
    for (const auto& o : v.objects)
        if (o.name == name) id = o.id;
    ColorStats s;
    openvdb::Vec3s lo(1e9f), hi(-1e9f);
    const auto owner = v.object->getConstAccessor();
    for (auto it = v.color->cbeginValueOn(); it; ++it) {
        if (owner.getValue(it.getCoord()) != id) continue;
        const openvdb::Vec3s c = *it;
        ++s.count;
        for (int k = 0; k < 3; ++k) {
            lo[k] = std::min(lo[k], c[k]);
            hi[k] = std::max(hi[k], c[k]);
        }
        if (c[0] > c[2] + 0.2f) ++s.redder;
        if (c[2] > c[0] + 0.2f) ++s.bluer;
    }
    for (int k = 0; k < 3; ++k)
        s.spread = std::max(s.spread, hi[k] - lo[k]);
    return s;
}

/// Voxelizes every scene at --size 8 (all at once: start-up and mesh reading dominate) and checks
/// each against its expectation.
TEST(Scenes, EveryBundledSceneVoxelizesWithItsObjectsNestedAndTranslucent) {
    const std::vector<std::string> names = sceneNames();
    for (const auto& [name, e] : expectations())
        EXPECT_NE(std::find(names.begin(), names.end(), name), names.end())
            << "scene " << name << " is missing from " << scenesDir();
    for (const auto& name : names)
        ASSERT_TRUE(expectations().count(name))
            << "scenes/" << name << " has no expectation in TestScenes.cc; add one";

    CliSandbox box;
    std::vector<std::vector<std::string>> commands;
    for (const auto& name : names)
        commands.push_back({"voxelize", (scenesDir() / name / "scene.json").string(), "--size", "8",
                            "-o", name + ".vdb", "-q", "--threads", "1"});
    const std::vector<CliResult> results = box.runAll(commands, /*timeoutSeconds=*/120.0);

    for (size_t k = 0; k < names.size(); ++k) {
        const std::string& name = names[k];
        SCOPED_TRACE("scenes/" + name);
        ASSERT_TRUE(results[k].exited && results[k].exitCode == 0) << results[k].describe();
        const SurfaceVolume v = readSurfaceVolume(box.path(name + ".vdb").string());
        const SceneExpectation& e = expectations().at(name);
        EXPECT_EQ(v.objects.size(), e.objects);
        // --size 8: the longest side of the print is 8 mm (within a voxel).
        const glm::dvec3 extent = glm::dvec3(v.dims) * v.voxelSize;
        EXPECT_NEAR(std::max({extent.x, extent.y, extent.z}), 8.0, v.voxelSize.z * 2 + 0.1);
        for (const auto& n : e.nesting)
            expectNested(name, v, n);
        for (const auto& a : e.alpha)
            expectAlpha(name, v, a);

        if (name == "default") {
            // The coloured part inside: Blub keeps its texture, so its colours vary widely.
            const ColorStats blub = colorStats(v, "blub");
            EXPECT_GT(blub.spread, 0.3f) << "blub's texture did not reach its surface voxels";
        }
        if (name == "noise") {
            // Red and blue wax: each covers a good share of the surface (bias 0.5).
            const ColorStats blub = colorStats(v, "blub");
            ASSERT_GT(blub.count, 0u);
            EXPECT_GT(double(blub.redder) / blub.count, 0.2);
            EXPECT_GT(double(blub.bluer) / blub.count, 0.2);
        }
    }
}

} // namespace
} // namespace metamer
