// metamer layout (layout/Layout.h): the shelf packing checked box by box (inside the plate, the
// gap between any two footprints, nothing left off that would have fitted), its count for equal
// boxes against the closed form, and whole trays read back through the scene loader: every
// copy's vertices inside the plate, on z = 0, apart by the gap, its objects where the input
// scene had them; refusals; the CLI's bytes twice and a tray voxelized at its real size.
#include "../cli/CliTestUtil.h"

#include <metamer/core/Error.h>
#include <metamer/io/Scene.h>
#include <metamer/io/TextureSampler.h>
#include <metamer/layout/Layout.h>
#include <metamer/voxelize/SceneObjects.h>
#include <metamer/voxelize/Voxelize.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <glm/common.hpp>

#include <random>

using namespace metamer;
using namespace metamer::test;

namespace {

#define EXPECT_CONTAINS(text, part)                                                                \
    EXPECT_NE(std::string(text).find(part), std::string::npos) << "in: " << (text)

// Placed coordinates are sums and products of a few doubles below 1000 mm: 1e-9 mm is a
// thousand times their rounding and a million times smaller than any gap tested.
constexpr double kRound = 1e-9;

struct Box {
    glm::dvec2 lo, hi;
};

/// Two footprints are at least `gap` apart along x or along y.
bool apart(const Box& a, const Box& b, double gap, double slack = 0.0) {
    return b.lo.x >= a.hi.x + gap - slack || a.lo.x >= b.hi.x + gap - slack ||
           b.lo.y >= a.hi.y + gap - slack || a.lo.y >= b.hi.y + gap - slack;
}

TEST(PackFootprints, InsideThePlateApartByTheGapAndNothingLeftThatFits) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> side(1.0, 30.0);
    std::vector<glm::dvec2> sizes;
    for (int k = 0; k < 300; ++k)
        sizes.push_back({side(rng), side(rng)});
    const double W = 200, D = 150, gap = 2.5;
    const auto at = packFootprints(sizes, W, D, gap);
    ASSERT_EQ(at.size(), sizes.size());
    std::vector<Box> placed;
    for (size_t k = 0; k < at.size(); ++k) {
        if (!at[k]) continue;
        const Box b{*at[k], *at[k] + sizes[k]};
        EXPECT_GE(b.lo.x, 0.0);
        EXPECT_GE(b.lo.y, 0.0);
        EXPECT_LE(b.hi.x, W);
        EXPECT_LE(b.hi.y, D);
        for (const Box& other : placed)
            EXPECT_TRUE(apart(b, other, gap)) << k;
        placed.push_back(b);
    }
    EXPECT_GT(placed.size(), 30u);
    EXPECT_LT(placed.size(), sizes.size()); // some are left off: the test covers that case
    // What is left off fits in no row's remaining width and not in a new row (shelf rule).
    double top = 0;
    std::map<double, std::pair<double, double>> rows; // y → (depth, right end)
    for (size_t k = 0; k < at.size(); ++k)
        if (at[k]) {
            auto& r = rows[at[k]->y];
            r.first = std::max(r.first, sizes[k].y);
            r.second = std::max(r.second, at[k]->x + sizes[k].x);
            top = std::max(top, at[k]->y + sizes[k].y);
        }
    // Items go by decreasing depth, so every row was deep enough: only its width stopped them.
    for (size_t k = 0; k < at.size(); ++k) {
        if (at[k]) continue;
        for (const auto& r : rows)
            if (sizes[k].y <= r.second.first) {
                EXPECT_GT(r.second.second + gap + sizes[k].x, W) << k;
            }
        EXPECT_GT(top + gap + sizes[k].y, D) << k;
    }
    EXPECT_EQ(packFootprints(sizes, W, D, gap), at); // deterministic
}

TEST(PackFootprints, EqualBoxesFillRowsAsTheClosedFormSays) {
    // n along x with n·w + (n − 1)·g ≤ W: n = ⌊(W + g)/(w + g)⌋; the same along y.
    for (const auto& [w, d, g, W, D] : std::vector<std::array<double, 5>>{
             {10, 7, 2, 100, 50}, {20, 20, 5, 100, 50}, {33, 12, 0, 100, 100}, {5, 5, 5, 4, 4}}) {
        const size_t expected =
            size_t(std::floor((W + g) / (w + g))) * size_t(std::floor((D + g) / (d + g)));
        const std::vector<glm::dvec2> sizes(200, glm::dvec2(w, d));
        const auto at = packFootprints(sizes, W, D, g);
        EXPECT_EQ(size_t(std::count_if(at.begin(), at.end(), [](auto& a) { return bool(a); })),
                  expected)
            << w << " " << d << " " << g;
        // The first ones in order are placed (stable order for equal boxes).
        for (size_t k = 0; k < expected; ++k)
            EXPECT_TRUE(at[k]) << k;
    }
}

class LayoutTest : public ::testing::Test {
protected:
    void SetUp() override {
        write("parts/cube.obj", objText(boxMesh({0, 0, 0}, {1, 1, 1})));
        write("parts/bar.obj", objText(boxMesh({0, 0, 0}, {4, 1, 1})));
        // 20 mm cubes (fitted by size) with a small cube inside at a fixed place, priority 1.
        write("scene/scene.json", R"({"size": 20, "objects": [
            {"mesh": "../parts/cube.obj", "name": "shell", "alpha": 0.25},
            {"mesh": "../parts/cube.obj", "name": "core", "priority": 1,
             "transform": {"scale": 0.25, "rotate": [0, 0, 30], "translate": [0.4, 0.3, 0.2]}}]})");
    }

    fs::path write(const std::string& relative, const std::string& text) {
        return mBox.write(relative, text);
    }
    std::string path(const std::string& relative) const { return mBox.path(relative).string(); }

    /// The tray written to out/tray.json, read back and loaded as `metamer print` would.
    LoadedScene reload(const LayoutResult& layout) {
        fs::create_directories(mBox.path("out"));
        writeScene(path("out/tray.json"), layout.tray);
        return loadScene(readScene(path("out/tray.json")), SceneOverrides{});
    }

    CliSandbox mBox;
};

Box footprint(const std::vector<VoxelizeObject>& objects, size_t from, size_t count,
              glm::dvec3* lo3 = nullptr, glm::dvec3* hi3 = nullptr) {
    glm::dvec3 lo(1e300), hi(-1e300);
    for (size_t o = from; o < from + count; ++o)
        for (const auto& v : objects[o].mesh.positions)
            lo = glm::min(lo, v), hi = glm::max(hi, v);
    if (lo3) *lo3 = lo;
    if (hi3) *hi3 = hi;
    return {glm::dvec2(lo), glm::dvec2(hi)};
}

TEST_F(LayoutTest, CopiesOfAScenePackedAsRigidGroups) {
    LayoutSettings settings;
    settings.plateWidth = 100;
    settings.plateDepth = 50;
    settings.gap = 5;
    settings.copies = 6;
    const Scene input = readScene(path("scene/scene.json"));
    const LoadedScene alone = loadScene(input, SceneOverrides{});
    const LayoutResult layout = layoutScenes({input}, settings);
    ASSERT_EQ(layout.items.size(), 6u);
    EXPECT_FALSE(layout.tray.scale);
    EXPECT_FALSE(layout.tray.size);
    ASSERT_EQ(layout.tray.objects.size(), 12u);
    // 4 in the first row (4 · 20 + 3 · 5 = 95 ≤ 100), 2 in the second.
    EXPECT_NEAR(layout.used.x, 95.0, kRound);
    EXPECT_NEAR(layout.used.y, 45.0, kRound);

    const LoadedScene tray = reload(layout);
    ASSERT_EQ(tray.objects.size(), 12u);
    EXPECT_EQ(tray.meshReads, 1u); // one file, 12 placements
    glm::dvec3 aloneLo, aloneHi;
    footprint(alone.objects, 0, 2, &aloneLo, &aloneHi);
    std::vector<Box> boxes;
    for (size_t c = 0; c < 6; ++c) {
        glm::dvec3 lo, hi;
        const Box b = footprint(tray.objects, 2 * c, 2, &lo, &hi);
        EXPECT_GE(b.lo.x, -kRound);
        EXPECT_GE(b.lo.y, -kRound);
        EXPECT_LE(b.hi.x, 100 + kRound);
        EXPECT_LE(b.hi.y, 50 + kRound);
        EXPECT_NEAR(lo.z, 0.0, kRound) << "stands on the plate";
        for (int a = 0; a < 3; ++a)
            EXPECT_NEAR(hi[a] - lo[a], 20.0, kRound); // real size
        for (const Box& other : boxes)
            EXPECT_TRUE(apart(b, other, 5.0, kRound)) << c;
        boxes.push_back(b);
        // Rigid: every vertex sits where it sat in the scene alone, relative to the group.
        for (size_t o = 0; o < 2; ++o) {
            const auto& placed = tray.objects[2 * c + o];
            const auto& original = alone.objects[o];
            EXPECT_EQ(placed.priority, original.priority);
            EXPECT_EQ(placed.alpha, original.alpha);
            EXPECT_EQ(placed.name, original.name + "#" + std::to_string(c + 1));
            ASSERT_EQ(placed.mesh.positions.size(), original.mesh.positions.size());
            for (size_t v = 0; v < placed.mesh.positions.size(); ++v)
                for (int a = 0; a < 3; ++a)
                    EXPECT_NEAR(placed.mesh.positions[v][a] - lo[a],
                                original.mesh.positions[v][a] - aloneLo[a], kRound);
        }
    }
}

TEST_F(LayoutTest, FootprintsAreOfTheVerticesAsPlacedAndInputsMix) {
    // A 4 × 1 mm bar turned 90° about z stands 1 × 4; a matrix-placed bar mirrored in x.
    write("turned.json", R"({"objects": [{"mesh": "parts/bar.obj",
        "transform": {"rotate": [0, 0, 90]}}]})");
    write("mirrored.json", R"({"objects": [{"mesh": "parts/bar.obj",
        "transform": {"matrix": [[-2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}}]})");
    LayoutSettings settings;
    settings.plateWidth = 30;
    settings.plateDepth = 30;
    settings.gap = 1;
    settings.copies = 3;
    const LayoutResult layout =
        layoutScenes({readScene(path("turned.json")), readScene(path("mirrored.json")),
                      sceneFromMeshFiles({path("parts/cube.obj")})},
                     settings);
    ASSERT_EQ(layout.items.size(), 9u);
    const LoadedScene tray = reload(layout);
    ASSERT_EQ(tray.objects.size(), 9u);
    EXPECT_EQ(tray.meshReads, 2u);
    std::vector<Box> boxes;
    const glm::dvec2 expect[3] = {{1, 4}, {8, 1}, {1, 1}};
    for (size_t k = 0; k < 9; ++k) {
        const Box b = footprint(tray.objects, k, 1);
        const glm::dvec2 size = b.hi - b.lo;
        EXPECT_NEAR(size.x, expect[k / 3].x, kRound) << k;
        EXPECT_NEAR(size.y, expect[k / 3].y, kRound) << k;
        EXPECT_GE(b.lo.x, -kRound);
        EXPECT_LE(b.hi.y, 30 + kRound);
        for (const Box& other : boxes)
            EXPECT_TRUE(apart(b, other, 1.0, kRound)) << k;
        boxes.push_back(b);
    }
    // The mirrored copies keep their matrix form, and their triangles outward.
    EXPECT_TRUE(layout.tray.objects[3].transform->matrix);
    for (size_t k = 0; k < 9; ++k) {
        double volume = 0;
        const MeshPart& m = tray.objects[k].mesh;
        for (const auto& t : m.triangles)
            volume +=
                glm::dot(m.positions[t[0]], glm::cross(m.positions[t[1]], m.positions[t[2]])) / 6;
        EXPECT_NEAR(volume, k < 3 ? 4.0 : k < 6 ? 8.0 : 1.0, 1e-9) << k;
    }
}

TEST_F(LayoutTest, RefusesWhatDoesNotFitSayingHowManyDo) {
    const Scene input = readScene(path("scene/scene.json"));
    LayoutSettings settings;
    settings.plateWidth = 100;
    settings.plateDepth = 50;
    settings.copies = 9; // 8 fit
    try {
        layoutScenes({input}, settings);
        ADD_FAILURE() << "expected an InputError";
    } catch (const InputError& e) {
        EXPECT_CONTAINS(e.what(), "only 8 of the 9 parts fit on the 100 × 50 mm plate with a 5 mm "
                                  "gap (8 copies or a larger plate would fit)");
    }
    settings.copies = 1;
    settings.plateWidth = 19;
    try {
        layoutScenes({input}, settings);
        ADD_FAILURE() << "expected an InputError";
    } catch (const InputError& e) {
        EXPECT_CONTAINS(e.what(), "scene.json: its footprint, 20 × 20 mm, is larger than the "
                                  "19 × 50 mm plate");
    }
    settings.plateWidth = 100;
    settings.plateHeight = 10;
    EXPECT_THROW(layoutScenes({input}, settings), InputError);
    settings.plateHeight.reset();
    write("voxel.json", R"({"voxel": [0.1, 0.1, 0.1], "objects": [{"mesh": "parts/cube.obj"}]})");
    write("voxel2.json", R"({"voxel": [0.2, 0.1, 0.1], "objects": [{"mesh": "parts/cube.obj"}]})");
    try {
        layoutScenes({readScene(path("voxel.json")), readScene(path("voxel2.json"))}, settings);
        ADD_FAILURE() << "expected an InputError";
    } catch (const InputError& e) {
        EXPECT_CONTAINS(e.what(), "give different voxel sizes");
    }
    const LayoutResult same =
        layoutScenes({readScene(path("voxel.json")), readScene(path("voxel.json"))}, settings);
    EXPECT_EQ(same.tray.voxel, glm::dvec3(0.1));
}

TEST_F(LayoutTest, ShadersCutEachCopyAsTheyCutTheSceneAlone) {
    // A 10 mm cube made clear below the middle of its x extent (plane-cut), 3 copies in a row.
    write("cut.json", R"({"size": 10, "objects": [{"mesh": "parts/cube.obj",
        "shader": {"type": "plane-cut", "axis": "x", "position": 0.5, "alpha": 0}}]})");
    LayoutSettings settings;
    settings.plateWidth = 40;
    settings.plateDepth = 20;
    settings.copies = 3;
    const LayoutResult layout = layoutScenes({readScene(path("cut.json"))}, settings);
    const LoadedScene tray = reload(layout);
    ASSERT_EQ(tray.objects.size(), 3u);
    std::vector<VoxelizeObject> objects = tray.objects;
    VoxelizeSettings vs;
    vs.voxelSize = glm::dvec3(0.3);
    TextureSampler textures;
    const SurfaceVolume v = voxelize(objects, vs, textures);
    // Per copy: surface voxels clear (α 0) exactly left of its own middle, opaque right of it.
    std::vector<Box> boxes;
    for (size_t c = 0; c < 3; ++c)
        boxes.push_back(footprint(tray.objects, c, 1));
    size_t clear[3] = {0, 0, 0}, opaque[3] = {0, 0, 0}, wrong = 0;
    for (auto it = v.surface->cbeginValueOn(); it; ++it) {
        const openvdb::Coord ijk = it.getCoord();
        const int id = v.object->tree().getValue(ijk);
        ASSERT_GE(id, 1);
        const size_t c = size_t(id - 1);
        const double x = v.originMm.x + (ijk.x() + 0.5) * v.voxelSize.x;
        const double mid = 0.5 * (boxes[c].lo.x + boxes[c].hi.x);
        if (std::abs(x - mid) < 1e-6) continue; // on the plane (none at this voxel size)
        const float a = v.alpha->tree().getValue(ijk);
        const bool left = x < mid;
        wrong += left != (a == 0.0f);
        (left ? clear : opaque)[c] += 1;
    }
    EXPECT_EQ(wrong, 0u);
    for (size_t c = 0; c < 3; ++c) {
        EXPECT_GT(clear[c], 500u) << c;
        EXPECT_GT(opaque[c], 500u) << c;
    }
    // The box written is the copy's bounding box.
    for (size_t c = 0; c < 3; ++c) {
        ASSERT_TRUE(layout.tray.objects[c].shaderBox);
        EXPECT_NEAR((*layout.tray.objects[c].shaderBox)[0].x, boxes[c].lo.x, kRound);
        EXPECT_NEAR((*layout.tray.objects[c].shaderBox)[1].x, boxes[c].hi.x, kRound);
    }
}

TEST_F(LayoutTest, CommandWritesTheSameBytesTwiceAndTheTrayPrintsAtRealSize) {
    const std::vector<std::string> args = {
        "layout", "scene/scene.json", "--copies", "6", "--plate", "100x50", "-o", "out/tray.json"};
    fs::create_directories(mBox.path("out"));
    const CliResult first = mBox.run(args);
    ASSERT_EQ(first.exitCode, 0) << first.describe();
    EXPECT_CONTAINS(first.err, "layout: 6 parts (12 scene objects) on the 100 × 50 mm plate");
    const std::string bytes = mBox.read("out/tray.json");
    EXPECT_CONTAINS(bytes, "\"mesh\":\"../parts/cube.obj\"");
    EXPECT_CONTAINS(bytes, "\"name\":\"core#6\"");
    const CliResult second = mBox.run(args);
    ASSERT_EQ(second.exitCode, 0) << second.describe();
    EXPECT_EQ(mBox.read("out/tray.json"), bytes);
    // The same to standard output, paths relative to the working folder.
    const CliResult toStdout =
        mBox.run({"layout", "scene/scene.json", "--copies", "6", "--plate", "100x50", "-q"});
    ASSERT_EQ(toStdout.exitCode, 0) << toStdout.describe();
    EXPECT_CONTAINS(toStdout.out, "\"mesh\":\"parts/cube.obj\"");

    // Voxelized as is: 95 × 45 × 20 mm, not fitted to the input's size of 20.
    const CliResult vox = mBox.run({"voxelize", "out/tray.json", "--voxel", "0.5,0.5,0.5", "-o",
                                    "tray.vdb", "--report", "report.json", "-q"});
    ASSERT_EQ(vox.exitCode, 0) << vox.describe();
    const auto report = nlohmann::json::parse(mBox.read("report.json"));
    EXPECT_EQ(report.at("counts").at("dims_x"), 190);
    EXPECT_EQ(report.at("counts").at("dims_y"), 90);
    EXPECT_EQ(report.at("counts").at("dims_z"), 40);
    EXPECT_EQ(report.at("counts").at("objects"), 12);
    EXPECT_EQ(report.at("inputs").size(), 2u) << "the scene, and its one mesh once";
}

TEST_F(LayoutTest, TheDocumentedTrayOfTheDefaultScene) {
    // docs/layout.md's example: 12 copies of scenes/default in one row of the J750 tray.
    const std::string scene = std::string(METAMER_SOURCE_DIR) + "/scenes/default/scene.json";
    const LoadedScene alone = loadScene(readScene(scene), SceneOverrides{});
    glm::dvec3 lo, hi;
    footprint(alone.objects, 0, alone.objects.size(), &lo, &hi);
    const double width = 12 * (hi.x - lo.x) + 11 * 5.0;
    ASSERT_LT(width, 490.0);
    const CliResult layout =
        mBox.run({"layout", scene, "--copies", "12", "--plate", "490x390", "-o", "tray.json"});
    ASSERT_EQ(layout.exitCode, 0) << layout.describe();
    EXPECT_EQ(readScene(path("tray.json")).objects.size(), 24u);
    const CliResult plan =
        mBox.run({"print", "tray.json", "--dry-run", "--voxel", "0.5,0.5,0.5", "-o", "job.gcvf"});
    ASSERT_EQ(plan.exitCode, 0) << plan.describe();
    // Real size: the row's width and the scene's own height (40 mm), in 0.5 mm voxels.
    const std::string dims = std::to_string(int(std::ceil(width / 0.5 - 1e-9))) + " × " +
                             std::to_string(int(std::ceil((hi.y - lo.y) / 0.5 - 1e-9))) + " × 80";
    EXPECT_CONTAINS(plan.out, "plan: " + dims + " voxels");
}

TEST_F(LayoutTest, CommandRefusalsLeaveNoOutput) {
    fs::create_directories(mBox.path("out"));
    const auto before = mBox.files();
    // Started together: the binary's start-up is most of each run.
    std::vector<std::vector<std::string>> commands = {
        {"layout", "scene/scene.json", "--copies", "9", "--plate", "100x50", "-o", "out/tray.json"},
        {"layout", "scene/scene.json"},
        {"layout", "scene/scene.json", "--plate", "100x50", "--copies", "0"},
        {"layout", "scene/scene.json", "--plate", "100x50x19", "-o", "out/tray.json"},
        {"layout", "scene/scene.json", "--plate", "100x50", "-o", "scene/scene.json"}};
    const std::vector<std::string> plates = {"100", "100x",        "100x50x", "0x50",
                                             "axb", "100x50x20x3", "-1x5"};
    for (const auto& plate : plates)
        commands.push_back({"layout", "scene/scene.json", "--plate=" + plate});
    const std::vector<CliResult> r = mBox.runAll(commands);
    EXPECT_EQ(r[0].exitCode, 1) << r[0].describe();
    EXPECT_CONTAINS(r[0].err, "only 8 of the 9 parts fit");
    EXPECT_EQ(r[1].exitCode, 2) << r[1].describe(); // no --plate
    EXPECT_CONTAINS(r[1].err, "--plate");
    EXPECT_EQ(r[2].exitCode, 2) << r[2].describe();
    EXPECT_CONTAINS(r[2].err, "--copies");
    EXPECT_EQ(r[3].exitCode, 1) << r[3].describe();
    EXPECT_CONTAINS(r[3].err, "20 mm tall, more than the plate's 19 mm");
    EXPECT_EQ(r[4].exitCode, 2) << r[4].describe(); // the output is an input
    for (size_t k = 0; k < plates.size(); ++k) {
        EXPECT_EQ(r[5 + k].exitCode, 2) << plates[k] << r[5 + k].describe();
        EXPECT_CONTAINS(r[5 + k].err, "--plate " + plates[k] + ": expected WIDTHxDEPTH");
    }
    EXPECT_EQ(newFiles(before, mBox.files()), std::set<std::string>{});
}

} // namespace
