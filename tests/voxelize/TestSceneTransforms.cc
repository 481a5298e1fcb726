// Per-object transforms in scenes (SceneObjects.h): the oracle is the test's own arithmetic — it
// moves the mesh's vertices itself, writes that mesh to a file, and the transformed scene must
// load to the same positions and voxelize to the same voxels. Also: a matrix equal to
// translate/rotate/scale, mirroring keeps triangles outward (signed volume) with their texture
// coordinates, transforms come before `size`, glTF placement is in mm, and a mesh placed many
// times is read once.
#include <metamer/core/Error.h>
#include <metamer/io/Scene.h>
#include <metamer/io/TextureSampler.h>
#include <metamer/voxelize/SceneObjects.h>
#include <metamer/voxelize/Voxelize.h>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <string>
#include <vector>

using namespace metamer;
namespace fs = std::filesystem;

namespace {

using Vec = std::array<double, 3>;

/// An irregular tetrahedron (edges 3, 2, 1.5 along the axes: no rotation or mirror maps it onto
/// itself), outward counter-clockwise, one colour and texture coordinate per vertex.
const std::vector<Vec> kTetra = {{0, 0, 0}, {3, 0, 0}, {0, 2, 0}, {0, 0, 1.5}};
const std::vector<std::array<int, 3>> kTetraFaces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
const std::vector<Vec> kColours = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 0}};
const std::vector<std::array<double, 2>> kUv = {{0, 0}, {1, 0}, {0, 1}, {1, 1}};

std::string number(double x) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", x);
    return buf;
}

/// OBJ text with vertex colours and texture coordinates; flip reverses every face's corners.
std::string tetraObj(const std::vector<Vec>& positions, bool flip = false) {
    std::string s;
    for (size_t k = 0; k < positions.size(); ++k)
        s += "v " + number(positions[k][0]) + " " + number(positions[k][1]) + " " +
             number(positions[k][2]) + " " + number(kColours[k][0]) + " " + number(kColours[k][1]) +
             " " + number(kColours[k][2]) + "\n";
    for (const auto& uv : kUv)
        s += "vt " + number(uv[0]) + " " + number(uv[1]) + "\n";
    for (auto f : kTetraFaces) {
        if (flip) std::swap(f[1], f[2]);
        s += "f";
        for (int c : f)
            s += " " + std::to_string(c + 1) + "/" + std::to_string(c + 1);
        s += "\n";
    }
    return s;
}

std::vector<Vec> mapped(const std::function<Vec(const Vec&)>& f) {
    std::vector<Vec> out;
    for (const auto& p : kTetra)
        out.push_back(f(p));
    return out;
}

class SceneTransformTest : public ::testing::Test {
protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        mDir = fs::temp_directory_path() /
               ("metamer-transform-" + std::to_string(getpid()) + "-" + info->name());
        fs::remove_all(mDir);
        fs::create_directories(mDir);
        write("tetra.obj", tetraObj(kTetra));
    }
    void TearDown() override { fs::remove_all(mDir); }

    std::string write(const std::string& relative, const std::string& text) const {
        const fs::path path = mDir / relative;
        fs::create_directories(path.parent_path());
        std::ofstream(path, std::ios::binary) << text;
        return path.string();
    }

    LoadedScene load(const std::string& sceneText) const {
        return loadScene(readScene(write("scene.json", sceneText)), SceneOverrides{});
    }

    fs::path mDir;
};

Vec rotX(const Vec& p, int quarters) {
    Vec r = p;
    for (int k = 0; k < (quarters % 4 + 4) % 4; ++k)
        r = {r[0], -r[2], r[1]};
    return r;
}
Vec rotY(const Vec& p, int quarters) {
    Vec r = p;
    for (int k = 0; k < (quarters % 4 + 4) % 4; ++k)
        r = {r[2], r[1], -r[0]};
    return r;
}
Vec rotZ(const Vec& p, int quarters) {
    Vec r = p;
    for (int k = 0; k < (quarters % 4 + 4) % 4; ++k)
        r = {-r[1], r[0], r[2]};
    return r;
}

/// Every voxel's object and colour, and the grid's placement, are equal.
void expectSameVoxels(const LoadedScene& a, const LoadedScene& b) {
    VoxelizeSettings settings;
    settings.voxelSize = glm::dvec3(0.1, 0.1, 0.1);
    std::vector<VoxelizeObject> oa = a.objects, ob = b.objects;
    for (auto& o : oa)
        o.source = o.name;
    for (auto& o : ob)
        o.source = o.name;
    TextureSampler textures;
    const SurfaceVolume va = voxelize(oa, settings, textures);
    const SurfaceVolume vb = voxelize(ob, settings, textures);
    ASSERT_EQ(va.dims, vb.dims);
    ASSERT_EQ(va.originMm, vb.originMm);
    ASSERT_GT(va.objects.at(0).surfaceVoxels, 100u);
    EXPECT_EQ(va.objects.at(0).ownedVoxels, vb.objects.at(0).ownedVoxels);
    EXPECT_EQ(va.objects.at(0).surfaceVoxels, vb.objects.at(0).surfaceVoxels);
    size_t differ = 0;
    for (int k = 0; k < va.dims.z; ++k)
        for (int j = 0; j < va.dims.y; ++j)
            for (int i = 0; i < va.dims.x; ++i) {
                const openvdb::Coord c(i, j, k);
                differ += va.object->tree().getValue(c) != vb.object->tree().getValue(c) ||
                          va.surface->tree().getValue(c) != vb.surface->tree().getValue(c) ||
                          va.color->tree().getValue(c) != vb.color->tree().getValue(c);
            }
    EXPECT_EQ(differ, 0u);
}

void expectSamePositions(const LoadedScene& a, const LoadedScene& b, double tolerance = 0.0) {
    ASSERT_EQ(a.objects.size(), b.objects.size());
    for (size_t o = 0; o < a.objects.size(); ++o) {
        const auto& pa = a.objects[o].mesh.positions;
        const auto& pb = b.objects[o].mesh.positions;
        ASSERT_EQ(pa.size(), pb.size());
        for (size_t v = 0; v < pa.size(); ++v)
            for (int c = 0; c < 3; ++c) {
                if (tolerance == 0.0)
                    EXPECT_EQ(pa[v][c], pb[v][c]) << "object " << o << " vertex " << v;
                else
                    EXPECT_NEAR(pa[v][c], pb[v][c], tolerance) << "object " << o << " vertex " << v;
            }
    }
}

double signedVolume(const MeshPart& m) {
    double v = 0;
    for (const auto& t : m.triangles) {
        const glm::dvec3 a = m.positions[t[0]], b = m.positions[t[1]], c = m.positions[t[2]];
        v += glm::dot(a, glm::cross(b, c)) / 6.0;
    }
    return v;
}

} // namespace

TEST_F(SceneTransformTest, TranslateRotateScaleIsTheMeshMovedBeforehand) {
    // scale [2, 0.5, 4], then 90° about x, 0° about y, 270° about z, then translate.
    const Vec t = {10.25, -4.5, 2.125};
    const auto oracle = [&](const Vec& p) {
        Vec q = {p[0] * 2, p[1] * 0.5, p[2] * 4};
        q = rotZ(rotY(rotX(q, 1), 0), 3);
        return Vec{q[0] + t[0], q[1] + t[1], q[2] + t[2]};
    };
    write("moved.obj", tetraObj(mapped(oracle)));
    const LoadedScene placed = load(R"({"objects": [{"mesh": "tetra.obj", "name": "a",
        "transform": {"translate": [10.25, -4.5, 2.125], "rotate": [90, 0, 270],
                      "scale": [2, 0.5, 4]}}]})");
    const LoadedScene moved = load(R"({"objects": [{"mesh": "moved.obj", "name": "a"}]})");
    expectSamePositions(placed, moved);
    expectSameVoxels(placed, moved);

    // The same map as a matrix (rows), and as 16 numbers.
    std::array<Vec, 4> columns; // images of e_x, e_y, e_z and the translation
    const Vec origin = oracle({0, 0, 0});
    for (int c = 0; c < 3; ++c) {
        Vec e = {0, 0, 0};
        e[size_t(c)] = 1;
        const Vec img = oracle(e);
        columns[size_t(c)] = {img[0] - origin[0], img[1] - origin[1], img[2] - origin[2]};
    }
    columns[3] = origin;
    std::string rows, flat;
    for (int r = 0; r < 3; ++r) {
        std::string row;
        for (int c = 0; c < 4; ++c)
            row += (c ? ", " : "") + number(columns[size_t(c)][size_t(r)]);
        rows += "[" + row + "], ";
        flat += row + ", ";
    }
    rows += "[0, 0, 0, 1]";
    flat += "0, 0, 0, 1";
    const LoadedScene byRows = load(R"({"objects": [{"mesh": "tetra.obj", "name": "a",
        "transform": {"matrix": [)" +
                                    rows + "]}}]}");
    const LoadedScene byFlat = load(R"({"objects": [{"mesh": "tetra.obj", "name": "a",
        "transform": {"matrix": [)" +
                                    flat + "]}}]}");
    expectSamePositions(byRows, moved);
    expectSamePositions(byFlat, moved);
    expectSameVoxels(byRows, moved);
}

TEST_F(SceneTransformTest, AnyAngleMatchesTheRotationWrittenOut) {
    // 30° about x, then −45° about y, then 100° about z, by the test's own matrices.
    const double d = 3.14159265358979323846 / 180.0;
    const auto rx = [](const Vec& p, double a) {
        return Vec{p[0], std::cos(a) * p[1] - std::sin(a) * p[2],
                   std::sin(a) * p[1] + std::cos(a) * p[2]};
    };
    const auto ry = [](const Vec& p, double a) {
        return Vec{std::cos(a) * p[0] + std::sin(a) * p[2], p[1],
                   -std::sin(a) * p[0] + std::cos(a) * p[2]};
    };
    const auto rz = [](const Vec& p, double a) {
        return Vec{std::cos(a) * p[0] - std::sin(a) * p[1], std::sin(a) * p[0] + std::cos(a) * p[1],
                   p[2]};
    };
    const LoadedScene placed = load(R"({"objects": [{"mesh": "tetra.obj", "name": "a",
        "transform": {"rotate": [30, -45, 100], "scale": 1.5, "translate": [1, 2, 3]}}]})");
    const auto& pos = placed.objects.at(0).mesh.positions;
    ASSERT_EQ(pos.size(), kTetra.size());
    for (size_t v = 0; v < kTetra.size(); ++v) {
        const Vec p = kTetra[v];
        Vec q = rz(ry(rx({p[0] * 1.5, p[1] * 1.5, p[2] * 1.5}, 30 * d), -45 * d), 100 * d);
        for (int c = 0; c < 3; ++c) // a few ulps of coordinates below 10 mm
            EXPECT_NEAR(pos[v][size_t(c)], q[size_t(c)] + double(c + 1), 1e-14) << v << " " << c;
    }
    // Rotations keep the volume and the orientation.
    EXPECT_NEAR(signedVolume(placed.objects[0].mesh), 1.5 * 1.5 * 1.5 * 1.5, 1e-12);
}

TEST_F(SceneTransformTest, MirroringKeepsTrianglesOutwardWithTheirTextureCoordinates) {
    const auto oracle = [](const Vec& p) { return Vec{5 - p[0], p[1], p[2]}; };
    write("mirrored.obj", tetraObj(mapped(oracle), /*flip=*/true));
    const LoadedScene placed = load(R"({"objects": [{"mesh": "tetra.obj", "name": "a",
        "transform": {"matrix": [[-1, 0, 0, 5], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}}]})");
    const LoadedScene original = load(R"({"objects": [{"mesh": "tetra.obj", "name": "a"}]})");
    const LoadedScene mirrored = load(R"({"objects": [{"mesh": "mirrored.obj", "name": "a"}]})");
    const MeshPart& m = placed.objects.at(0).mesh;
    // Outward: the signed volume stays that of the tetrahedron (3 · 2 · 1.5 / 6), not its negative.
    EXPECT_NEAR(signedVolume(original.objects[0].mesh), 1.5, 1e-12);
    EXPECT_NEAR(signedVolume(m), 1.5, 1e-12);
    // Each corner keeps its texture coordinate and colour.
    ASSERT_EQ(m.cornerTexcoords.size(), 3 * m.triangles.size());
    const MeshPart& o = original.objects[0].mesh;
    for (size_t t = 0; t < m.triangles.size(); ++t) {
        std::set<std::pair<std::array<double, 3>, std::array<float, 2>>> got, want;
        for (int c = 0; c < 3; ++c) {
            const glm::dvec3 p = m.positions[m.triangles[t][c]];
            got.insert(
                {{p.x, p.y, p.z},
                 {m.cornerTexcoords[3 * t + size_t(c)].x, m.cornerTexcoords[3 * t + size_t(c)].y}});
            const glm::dvec3 q = o.positions[o.triangles[t][c]];
            want.insert(
                {{5 - q.x, q.y, q.z},
                 {o.cornerTexcoords[3 * t + size_t(c)].x, o.cornerTexcoords[3 * t + size_t(c)].y}});
        }
        EXPECT_EQ(got, want) << "triangle " << t;
    }
    expectSamePositions(placed, mirrored);
    expectSameVoxels(placed, mirrored);
}

TEST_F(SceneTransformTest, SizeFitsThePrintAsPlaced) {
    // Two copies 10 units apart along x: 3 + 10 = 13 units long, fitted to 26 mm.
    const LoadedScene s = load(R"({"size": 26, "objects": [{"mesh": "tetra.obj"},
        {"mesh": "tetra.obj", "transform": {"translate": [10, 0, 0]}}]})");
    double lo = 1e300, hi = -1e300;
    for (const auto& o : s.objects)
        for (const auto& v : o.mesh.positions)
            lo = std::min(lo, v.x), hi = std::max(hi, v.x);
    EXPECT_DOUBLE_EQ(hi - lo, 26.0);
    EXPECT_DOUBLE_EQ(s.scale, 2.0);
    // And `scale` multiplies the placed scene: the translation is in scene units.
    const LoadedScene scaled = load(R"({"scale": 2, "objects": [
        {"mesh": "tetra.obj", "transform": {"translate": [10, 0, 0]}}]})");
    EXPECT_EQ(scaled.objects[0].mesh.positions[0], glm::dvec3(20, 0, 0));
    EXPECT_EQ(scaled.objects[0].mesh.positions[1], glm::dvec3(26, 0, 0));
}

TEST_F(SceneTransformTest, GltfIsPlacedInMillimetres) {
    const std::string glb =
        std::string(METAMER_TEST_DATA) + "/gltf/BoxVertexColors/BoxVertexColors.glb";
    const std::string text = R"({"objects": [{"mesh": ")" + glb + R"("},
        {"mesh": ")" + glb + R"(", "transform": {"translate": [5, 0, 0]}}]})";
    const LoadedScene s = load(text);
    ASSERT_EQ(s.objects.size() % 2, 0u);
    const size_t half = s.objects.size() / 2;
    for (size_t o = 0; o < half; ++o) {
        const auto& a = s.objects[o].mesh.positions;
        const auto& b = s.objects[o + half].mesh.positions;
        ASSERT_EQ(a.size(), b.size());
        for (size_t v = 0; v < a.size(); ++v)
            EXPECT_EQ(b[v], a[v] + glm::dvec3(5, 0, 0));
    }
}

TEST_F(SceneTransformTest, AMeshPlacedManyTimesIsReadOnce) {
    std::string objects;
    for (int k = 0; k < 100; ++k)
        objects += std::string(k ? ", " : "") + R"({"mesh": ")" +
                   (k % 3 == 0   ? "tetra.obj"
                    : k % 3 == 1 ? "./tetra.obj"
                                 : "sub/../tetra.obj") +
                   R"(", "transform": {"translate": [)" + std::to_string(4 * k) + ", 0, 0]}}";
    fs::create_directories(mDir / "sub");
    // A symbolic link to the file is the same file.
    fs::create_symlink(mDir / "tetra.obj", mDir / "link.obj");
    objects += R"(, {"mesh": "link.obj", "transform": {"translate": [400, 0, 0]}})";
    const LoadedScene s = load(R"({"objects": [)" + objects + "]}");
    EXPECT_EQ(s.meshReads, 1u);
    EXPECT_EQ(s.inputs.size(), 1u);
    ASSERT_EQ(s.objects.size(), 101u);
    // Every copy has the whole mesh, moved.
    for (size_t k = 0; k < 101; ++k) {
        ASSERT_EQ(s.objects[k].mesh.triangles.size(), 4u);
        EXPECT_EQ(s.objects[k].mesh.positions[1], glm::dvec3(3 + 4.0 * double(k), 0, 0));
        EXPECT_EQ(s.objects[k].mesh.vertexColors.size(), 4u);
    }
    // Two files: two reads.
    write("other.obj", tetraObj(kTetra));
    const LoadedScene two = load(R"({"objects": [{"mesh": "tetra.obj"}, {"mesh": "other.obj"},
        {"mesh": "tetra.obj"}]})");
    EXPECT_EQ(two.meshReads, 2u);
    EXPECT_EQ(two.inputs, (std::vector<std::string>{(mDir / "tetra.obj").string(),
                                                    (mDir / "other.obj").string()}));
}

TEST_F(SceneTransformTest, AShaderBoxIsWhereTheShadersCoordinatesRun) {
    // plane-cut below x = 0.5 of the box [10, 14] scene units, scale 2: below x = 24 mm.
    const LoadedScene s = load(R"({"scale": 2, "objects": [{"mesh": "tetra.obj",
        "shader": {"type": "plane-cut", "axis": "x", "position": 0.5, "alpha": 0},
        "shader_box": [[10, 0, 0], [14, 1, 1]]}]})");
    ASSERT_TRUE(s.objects.at(0).shader);
    ShadeSample samples[2];
    for (auto& x : samples) {
        x.printCoord = glm::dvec3(0.9); // the whole print's: above the cut, to be replaced
        x.rgba = glm::vec4(1, 1, 1, 1);
    }
    samples[0].positionMm = glm::dvec3(23.9, 0.5, 0.5);
    samples[1].positionMm = glm::dvec3(24.1, 0.5, 0.5);
    s.objects[0].shader->shade(samples, 2);
    EXPECT_EQ(samples[0].rgba.a, 0.0f);
    EXPECT_EQ(samples[1].rgba.a, 1.0f);
    // With size, the box is fitted with the print: 3 units → 6 mm, so the cut is at 2 · 12 = 24.
    const LoadedScene fitted = load(R"({"size": 6, "objects": [{"mesh": "tetra.obj",
        "shader": {"type": "plane-cut", "axis": "x", "position": 0.5, "alpha": 0},
        "shader_box": [[10, 0, 0], [14, 1, 1]]}]})");
    for (auto& x : samples)
        x.rgba = glm::vec4(1, 1, 1, 1);
    fitted.objects.at(0).shader->shade(samples, 2);
    EXPECT_EQ(samples[0].rgba.a, 0.0f);
    EXPECT_EQ(samples[1].rgba.a, 1.0f);
    // Without a box the shader sees the print's coordinates as given.
    const LoadedScene plain = load(R"({"objects": [{"mesh": "tetra.obj",
        "shader": {"type": "plane-cut", "axis": "x", "position": 0.5, "alpha": 0}}]})");
    for (auto& x : samples)
        x.rgba = glm::vec4(1, 1, 1, 1), x.printCoord = glm::dvec3(0.4);
    plain.objects.at(0).shader->shade(samples, 2);
    EXPECT_EQ(samples[0].rgba.a, 0.0f);
    EXPECT_EQ(samples[1].rgba.a, 0.0f);
}
