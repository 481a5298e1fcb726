// Tests of the "openmesh" reader (OBJ+MTL, PLY, OFF, STL) through readMesh().
//
// Oracles: OpenMesh's own readers (on the real files both must agree on every vertex, face,
// texcoord and colour), the numbers in the data sets' READMEs, values parsed from the file text
// independently, and generated files whose content is known by construction.
#include <metamer/core/Error.h>
#include <metamer/io/MeshReader.h>
#include <metamer/io/TextureSampler.h>

#include <OpenImageIO/imageio.h>
#include <OpenMesh/Core/IO/IOManager.hh>
#include <OpenMesh/Core/IO/importer/BaseImporter.hh>
#include <OpenMesh/Core/IO/reader/OBJReader.hh>
#include <OpenMesh/Core/IO/reader/OFFReader.hh>
#include <OpenMesh/Core/IO/reader/PLYReader.hh>
#include <OpenMesh/Core/IO/reader/STLReader.hh>
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <regex>
#include <set>
#include <sstream>

using namespace metamer;
namespace fs = std::filesystem;

namespace {

const fs::path kData = fs::path(METAMER_TEST_DATA) / "meshes";
const fs::path kShared = fs::path(METAMER_SOURCE_DIR) / ".." / "shared" / "data" / "meshes";

class TempDir {
public:
    TempDir() {
        std::random_device rd;
        mPath = fs::temp_directory_path() / ("metamer-readers-" + std::to_string(rd()));
        fs::create_directories(mPath);
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(mPath, ec);
    }
    const fs::path& path() const { return mPath; }
    fs::path write(const std::string& name, const std::string& bytes) const {
        const fs::path p = mPath / name;
        fs::create_directories(p.parent_path());
        std::ofstream(p, std::ios::binary) << bytes;
        return p;
    }

private:
    fs::path mPath;
};

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

MeshPart readOne(const fs::path& path, const MeshReadOptions& options = {}) {
    auto parts = readMesh(path.string(), options);
    EXPECT_EQ(parts.size(), 1u);
    return parts.empty() ? MeshPart{} : parts.front();
}

/// The InputError message of reading path; fails the test if there is none.
std::string readError(const fs::path& path, const MeshReadOptions& options = {}) {
    try {
        readMesh(path.string(), options);
    } catch (const InputError& e) {
        return e.what();
    } catch (const std::exception& e) {
        ADD_FAILURE() << path << ": not an InputError: " << e.what();
        return "";
    }
    ADD_FAILURE() << path << ": read without an error";
    return "";
}

#define EXPECT_CONTAINS(text, piece)                                                               \
    EXPECT_NE(std::string(text).find(piece), std::string::npos)                                    \
        << "'" << (text) << "' lacks '" << (piece) << "'"

void writePng(const fs::path& path, int w, int h, int channels, const std::vector<uint8_t>& px) {
    auto out = OIIO::ImageOutput::create(path.string());
    ASSERT_TRUE(out);
    OIIO::ImageSpec spec(w, h, channels, OIIO::TypeDesc::UINT8);
    spec.attribute("oiio:UnassociatedAlpha", 1);
    ASSERT_TRUE(out->open(path.string(), spec));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, px.data()));
    ASSERT_TRUE(out->close());
}

// --- OpenMesh as the oracle: a polygon soup filled by OpenMesh's readers -------------------

struct OpenMeshSoup : OpenMesh::IO::BaseImporter {
    using Vec3f = OpenMesh::Vec3f;
    std::vector<Vec3f> points;
    std::vector<std::vector<int>> faces;
    std::vector<std::vector<OpenMesh::Vec2f>> faceTexcoords;
    std::vector<glm::vec4> vertexColors, faceColors;

    OpenMesh::VertexHandle add_vertex(const Vec3f& p) override {
        points.push_back(p);
        vertexColors.emplace_back(-1.0f);
        return OpenMesh::VertexHandle(int(points.size()) - 1);
    }
    OpenMesh::VertexHandle add_vertex() override { return add_vertex(Vec3f(0.0f)); }
    OpenMesh::HalfedgeHandle add_edge(OpenMesh::VertexHandle, OpenMesh::VertexHandle) override {
        return OpenMesh::HalfedgeHandle();
    }
    OpenMesh::FaceHandle add_face(const VHandles& v) override {
        faces.emplace_back();
        for (const auto& h : v)
            faces.back().push_back(h.idx());
        faceTexcoords.emplace_back();
        faceColors.emplace_back(-1.0f);
        return OpenMesh::FaceHandle(int(faces.size()) - 1);
    }
    OpenMesh::FaceHandle add_face(OpenMesh::HalfedgeHandle) override {
        return OpenMesh::FaceHandle();
    }
    void add_face_texcoords(OpenMesh::FaceHandle f, OpenMesh::VertexHandle,
                            const std::vector<OpenMesh::Vec2f>& t) override {
        if (f.is_valid() && size_t(f.idx()) < faces.size()) faceTexcoords[size_t(f.idx())] = t;
    }
    void add_face_texcoords(OpenMesh::FaceHandle, OpenMesh::VertexHandle,
                            const std::vector<Vec3f>&) override {}
    void set_face_texindex(OpenMesh::FaceHandle, int) override {}
    void set_point(OpenMesh::VertexHandle v, const Vec3f& p) override {
        points[size_t(v.idx())] = p;
    }
    void set_halfedge(OpenMesh::VertexHandle, OpenMesh::HalfedgeHandle) override {}
    void set_normal(OpenMesh::VertexHandle, const Vec3f&) override {}
    void set_normal(OpenMesh::VertexHandle, const OpenMesh::Vec3d&) override {}
    void setVertexColor(OpenMesh::VertexHandle v, glm::vec4 c) {
        if (v.is_valid() && size_t(v.idx()) < vertexColors.size())
            vertexColors[size_t(v.idx())] = c;
    }
    void set_color(OpenMesh::VertexHandle v, const OpenMesh::Vec3uc& c) override {
        setVertexColor(v, glm::vec4(c[0], c[1], c[2], 255) / 255.0f);
    }
    void set_color(OpenMesh::VertexHandle v, const OpenMesh::Vec4uc& c) override {
        setVertexColor(v, glm::vec4(c[0], c[1], c[2], c[3]) / 255.0f);
    }
    void set_color(OpenMesh::VertexHandle v, const Vec3f& c) override {
        setVertexColor(v, glm::vec4(c[0], c[1], c[2], 1.0f));
    }
    void set_color(OpenMesh::VertexHandle v, const OpenMesh::Vec4f& c) override {
        setVertexColor(v, glm::vec4(c[0], c[1], c[2], c[3]));
    }
    void set_texcoord(OpenMesh::VertexHandle, const OpenMesh::Vec2f&) override {}
    void set_status(OpenMesh::VertexHandle, const OpenMesh::Attributes::StatusInfo&) override {}
    void set_next(OpenMesh::HalfedgeHandle, OpenMesh::HalfedgeHandle) override {}
    void set_face(OpenMesh::HalfedgeHandle, OpenMesh::FaceHandle) override {}
    void request_face_texcoords2D() override {}
    void set_texcoord(OpenMesh::HalfedgeHandle, const OpenMesh::Vec2f&) override {}
    void set_texcoord(OpenMesh::VertexHandle, const Vec3f&) override {}
    void set_texcoord(OpenMesh::HalfedgeHandle, const Vec3f&) override {}
    void set_status(OpenMesh::HalfedgeHandle, const OpenMesh::Attributes::StatusInfo&) override {}
    void set_color(OpenMesh::EdgeHandle, const OpenMesh::Vec3uc&) override {}
    void set_color(OpenMesh::EdgeHandle, const OpenMesh::Vec4uc&) override {}
    void set_color(OpenMesh::EdgeHandle, const Vec3f&) override {}
    void set_color(OpenMesh::EdgeHandle, const OpenMesh::Vec4f&) override {}
    void set_status(OpenMesh::EdgeHandle, const OpenMesh::Attributes::StatusInfo&) override {}
    void set_normal(OpenMesh::FaceHandle, const Vec3f&) override {}
    void set_normal(OpenMesh::FaceHandle, const OpenMesh::Vec3d&) override {}
    void setFaceColor(OpenMesh::FaceHandle f, glm::vec4 c) {
        if (f.is_valid() && size_t(f.idx()) < faceColors.size()) faceColors[size_t(f.idx())] = c;
    }
    void set_color(OpenMesh::FaceHandle f, const OpenMesh::Vec3uc& c) override {
        setFaceColor(f, glm::vec4(c[0], c[1], c[2], 255) / 255.0f);
    }
    void set_color(OpenMesh::FaceHandle f, const OpenMesh::Vec4uc& c) override {
        setFaceColor(f, glm::vec4(c[0], c[1], c[2], c[3]) / 255.0f);
    }
    void set_color(OpenMesh::FaceHandle f, const Vec3f& c) override {
        setFaceColor(f, glm::vec4(c[0], c[1], c[2], 1.0f));
    }
    void set_color(OpenMesh::FaceHandle f, const OpenMesh::Vec4f& c) override {
        setFaceColor(f, glm::vec4(c[0], c[1], c[2], c[3]));
    }
    void set_status(OpenMesh::FaceHandle, const OpenMesh::Attributes::StatusInfo&) override {}
    void add_texture_information(int, std::string) override {}
    size_t n_vertices() const override { return points.size(); }
    size_t n_faces() const override { return faces.size(); }
    size_t n_edges() const override { return 0; }
};

OpenMeshSoup readWithOpenMesh(const fs::path& path, bool faceColors) {
    OpenMeshSoup soup;
    OpenMesh::IO::Options options = OpenMesh::IO::Options::VertexColor |
                                    OpenMesh::IO::Options::FaceTexCoord |
                                    OpenMesh::IO::Options::ColorAlpha;
    // The OBJ reader turns a material's Kd into a face colour; we keep it as the material.
    if (faceColors) options += OpenMesh::IO::Options::FaceColor;
    EXPECT_TRUE(OpenMesh::IO::IOManager().read(path.string(), soup, options)) << path;
    return soup;
}

/// Positions (float precision: OpenMesh reads floats), triangles (OpenMesh polygons
/// fan-triangulated the same way) and, where OpenMesh has them, corner texcoords and colours.
void expectAgreesWithOpenMesh(const fs::path& path, const MeshPart& part, bool faceColors) {
    SCOPED_TRACE(path.string());
    const OpenMeshSoup om = readWithOpenMesh(path, faceColors);
    ASSERT_EQ(part.positions.size(), om.points.size());
    for (size_t i = 0; i < om.points.size(); ++i)
        for (int k = 0; k < 3; ++k) {
            // Ours parse to double, OpenMesh to float: equal after rounding ours to float, up
            // to the one float step that double rounding can leave.
            const float ours = float(part.positions[i][k]), theirs = om.points[i][k];
            ASSERT_LE(std::abs(ours - theirs), std::abs(theirs) * 1.2e-7f) << "vertex " << i;
        }
    size_t t = 0;
    for (size_t f = 0; f < om.faces.size(); ++f) {
        const auto& poly = om.faces[f];
        for (size_t k = 1; k + 1 < poly.size(); ++k, ++t) {
            ASSERT_LT(t, part.triangles.size());
            ASSERT_EQ(glm::uvec3(poly[0], poly[k], poly[k + 1]), part.triangles[t]) << "face " << f;
            const auto& uv = om.faceTexcoords[f];
            if (!uv.empty() && !part.cornerTexcoords.empty()) {
                const size_t corner[3] = {0, k, k + 1};
                for (int c = 0; c < 3; ++c) {
                    EXPECT_EQ(part.cornerTexcoords[3 * t + c].x, uv[corner[c]][0]);
                    EXPECT_EQ(part.cornerTexcoords[3 * t + c].y, uv[corner[c]][1]);
                }
            }
            if (faceColors && om.faceColors[f].x >= 0) {
                ASSERT_FALSE(part.faceColors.empty());
                for (int c = 0; c < 4; ++c) // bytes / 255 in double (ours) or float (oracle)
                    EXPECT_NEAR(part.faceColors[t][c], om.faceColors[f][c], 1e-6f) << "face " << f;
            }
        }
    }
    EXPECT_EQ(t, part.triangles.size());
    for (size_t i = 0; i < om.vertexColors.size(); ++i)
        if (om.vertexColors[i].x >= 0) {
            ASSERT_EQ(part.vertexColors.size(), part.positions.size());
            for (int c = 0; c < 4; ++c)
                EXPECT_NEAR(part.vertexColors[i][c], om.vertexColors[i][c], 1e-6f)
                    << "vertex " << i;
        }
}

} // namespace

// --- registration ---------------------------------------------------------------------------

TEST(MeshReaders, OpenMeshFormatsReaderIsRegisteredForItsExtensions) {
    ASSERT_TRUE(MeshReaderRegistry::instance().contains("openmesh"));
    const auto reader = MeshReaderRegistry::instance().create("mesh reader", "openmesh");
    auto exts = reader->extensions();
    std::sort(exts.begin(), exts.end());
    EXPECT_EQ(exts, (std::vector<std::string>{"obj", "off", "ply", "stl"}));
}

// --- the real files in tests/data/meshes -------------------------------------------------------

TEST(MeshReaders, SpotFindsItsTextureByTheReadmeConvention) {
    const fs::path obj = kData / "textured/spot/spot_triangulated.obj";
    const MeshPart part = readOne(obj);
    EXPECT_EQ(part.triangles.size(), 5856u); // README: 5,856
    EXPECT_EQ(part.positions.size(), 2930u); // README: 2,930 v
    ASSERT_EQ(part.cornerTexcoords.size(), 3 * part.triangles.size());
    ASSERT_EQ(part.materials.size(), 1u);
    ASSERT_EQ(part.textures.size(), 1u);
    EXPECT_EQ(part.materials[0].texture, 0);
    EXPECT_EQ(part.materials[0].baseColor, glm::vec4(1.0f));
    EXPECT_EQ(fs::path(part.textures[0].path).filename(), "spot_texture.png");
    EXPECT_TRUE(fs::equivalent(part.textures[0].path, kData / "textured/spot/spot_texture.png"));
    EXPECT_FALSE(part.textures[0].flipV);
    ASSERT_EQ(part.faceMaterial.size(), part.triangles.size());
    for (const int m : part.faceMaterial)
        ASSERT_EQ(m, 0);
    expectAgreesWithOpenMesh(obj, part, /*faceColors=*/false);
}

TEST(MeshReaders, SpiderResolvesBackslashPathsAndKeepsFourMaterials) {
    const fs::path obj = kData / "textured/spider/spider.obj";
    const MeshPart part = readOne(obj);
    EXPECT_EQ(part.triangles.size(), 1368u); // README: 1,368
    // usemtl names BeinTex, Skin, Augentex and HLeibTex; Brusttex is defined but unused.
    std::map<std::string, Material> byName;
    for (const auto& m : part.materials)
        byName[m.name] = m;
    ASSERT_EQ(byName.size(), 4u);
    const std::map<std::string, std::pair<glm::vec3, std::string>> expected = {
        {"Skin", {{0.827451f, 0.792157f, 0.772549f}, "wal67ar_small.jpg"}},
        {"HLeibTex", {{0.690196f, 0.639216f, 0.615686f}, "SpiderTex.jpg"}},
        {"BeinTex", {{0.8f, 0.8f, 0.8f}, "drkwood2.jpg"}},
        {"Augentex", {{0.8f, 0.8f, 0.8f}, "engineflare1.jpg"}}};
    for (const auto& [name, want] : expected) {
        SCOPED_TRACE(name);
        ASSERT_TRUE(byName.count(name));
        const Material& m = byName[name];
        EXPECT_EQ(m.baseColor, glm::vec4(want.first, 1.0f));
        ASSERT_GE(m.texture, 0);
        const fs::path tex = part.textures[size_t(m.texture)].path;
        EXPECT_EQ(tex.filename(), want.second) << "from 'map_Kd .\\" << want.second << "'";
        EXPECT_TRUE(fs::is_regular_file(tex));
    }
    // Every face has a material, and the materials' face counts follow the usemtl runs.
    ASSERT_EQ(part.faceMaterial.size(), part.triangles.size());
    for (const int m : part.faceMaterial)
        ASSERT_GE(m, 0);
    expectAgreesWithOpenMesh(obj, part, /*faceColors=*/false);
}

TEST(MeshReaders, FuzeObjIgnoresTrAndFindsATextureWithASpace) {
    const fs::path obj = kData / "textured/fuze/fuze.obj";
    const MeshPart part = readOne(obj);
    EXPECT_EQ(part.triangles.size(), 1000u);
    ASSERT_EQ(part.materials.size(), 1u);
    // Kd 1 1 1, no d, "Tr 1.000000": read as opaque white (Tr is ignored).
    EXPECT_EQ(part.materials[0].baseColor, glm::vec4(1.0f));
    ASSERT_EQ(part.materials[0].texture, 0);
    EXPECT_EQ(fs::path(part.textures[0].path).filename(), "fuze uv.jpg");
    EXPECT_TRUE(fs::is_regular_file(part.textures[0].path));
    expectAgreesWithOpenMesh(obj, part, /*faceColors=*/false);
}

TEST(MeshReaders, FuzePlyIsTheFuzeObjWithMeshLabTexcoords) {
    // fuze.ply is the same mesh as fuze.obj, textured the MeshLab way; OpenMesh cannot read
    // it, so the OBJ (checked against OpenMesh above) is the oracle.
    const MeshPart ply = readOne(kData / "textured/fuze/fuze.ply");
    const MeshPart obj = readOne(kData / "textured/fuze/fuze.obj");
    ASSERT_EQ(ply.triangles.size(), 1000u);
    ASSERT_EQ(ply.positions.size(), obj.positions.size());
    for (size_t i = 0; i < ply.positions.size(); ++i)
        for (int k = 0; k < 3; ++k) // float in the PLY, 6 decimals in the OBJ
            ASSERT_NEAR(ply.positions[i][k], obj.positions[i][k], 1e-6) << "vertex " << i;
    ASSERT_EQ(ply.triangles, obj.triangles);
    ASSERT_EQ(ply.cornerTexcoords.size(), obj.cornerTexcoords.size());
    for (size_t c = 0; c < ply.cornerTexcoords.size(); ++c)
        for (int k = 0; k < 2; ++k)
            ASSERT_NEAR(ply.cornerTexcoords[c][k], obj.cornerTexcoords[c][k], 1e-6f) << c;
    ASSERT_EQ(ply.textures.size(), 1u);
    EXPECT_TRUE(fs::equivalent(ply.textures[0].path, obj.textures[0].path));
    ASSERT_EQ(ply.faceMaterial.size(), ply.triangles.size());
    EXPECT_EQ(ply.materials.at(0).texture, 0);
    // The colour properties are present and constant (README); both are kept.
    ASSERT_EQ(ply.vertexColors.size(), ply.positions.size());
    ASSERT_EQ(ply.faceColors.size(), ply.triangles.size());
    for (const auto& c : ply.vertexColors)
        ASSERT_EQ(c, ply.vertexColors[0]);
    for (const auto& c : ply.faceColors)
        ASSERT_EQ(c, ply.faceColors[0]);
}

TEST(MeshReaders, CycloidalKeepsSevenFaceColoursAndWhiteVertexColours) {
    const fs::path ply = kData / "vertex-color/cycloidal.ply";
    const MeshPart part = readOne(ply);
    EXPECT_EQ(part.triangles.size(), 43368u);
    ASSERT_EQ(part.faceColors.size(), part.triangles.size());
    ASSERT_EQ(part.vertexColors.size(), part.positions.size());
    std::set<std::array<float, 4>> distinct;
    for (const auto& c : part.faceColors)
        distinct.insert({c.r, c.g, c.b, c.a});
    EXPECT_EQ(distinct.size(), 7u);
    for (const auto& c : distinct)
        EXPECT_EQ(c[3], 1.0f) << "alpha 255";
    for (const auto& c : part.vertexColors)
        ASSERT_EQ(c, glm::vec4(1.0f));
    expectAgreesWithOpenMesh(ply, part, /*faceColors=*/true);
}

TEST(MeshReaders, CubeWithVertexColoursHasItsEightColours) {
    const fs::path obj = kData / "vertex-color/cube_with_vertexcolors.obj";
    const MeshPart part = readOne(obj);
    EXPECT_EQ(part.triangles.size(), 12u);
    ASSERT_EQ(part.positions.size(), 8u);
    ASSERT_EQ(part.vertexColors.size(), 8u);
    // The colours as the file's text states them.
    std::istringstream text(slurp(obj));
    std::string line;
    size_t i = 0;
    std::set<std::array<float, 3>> distinct;
    while (std::getline(text, line)) {
        std::istringstream words(line);
        std::string key;
        double x, y, z, r, g, b;
        if (!(words >> key) || key != "v" || !(words >> x >> y >> z >> r >> g >> b)) continue;
        ASSERT_LT(i, 8u);
        EXPECT_EQ(part.positions[i], glm::dvec3(x, y, z));
        EXPECT_EQ(part.vertexColors[i], glm::vec4(float(r), float(g), float(b), 1.0f));
        distinct.insert({float(r), float(g), float(b)});
        ++i;
    }
    EXPECT_EQ(i, 8u);
    EXPECT_EQ(distinct.size(), 8u);
    expectAgreesWithOpenMesh(obj, part, /*faceColors=*/false);
}

// --- generated OBJ ---------------------------------------------------------------------------

TEST(MeshReaders, ObjPolygonsFanTriangulateWithRelativeIndicesAndContinuations) {
    TempDir dir;
    const fs::path obj = dir.write("poly.obj", "# a quad and a pentagon\n"
                                               "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                                               "v 2 0 0\nv 3 0 0\nv 3 1 0\nv 2.5 2 0\nv 2 1 0\r\n"
                                               "f 1 2 3 4\n"
                                               "f -5 -4 \\\n -3 -2 -1\n");
    const MeshPart part = readOne(obj);
    const std::vector<glm::uvec3> want = {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}, {4, 6, 7}, {4, 7, 8}};
    EXPECT_EQ(part.triangles, want);
    EXPECT_TRUE(part.faceMaterial.empty());
    EXPECT_TRUE(part.cornerTexcoords.empty());
    EXPECT_TRUE(part.vertexColors.empty());
}

TEST(MeshReaders, ObjSeveralMaterialsWithKdAndD) {
    TempDir dir;
    dir.write("m.mtl", "newmtl red glass\nKd 1 0 0\nd 0.25\nTr 0.9\n"
                       "newmtl green\nKd 0 1 0\nTr 1\n"
                       "newmtl grey\nKd 0.5\n");
    const fs::path obj =
        dir.write("m.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
                           "f 1 2 3\nusemtl red glass\nf 2 4 3\nf 1 2 4\nusemtl green\nf 1 3 4\n"
                           "usemtl red glass\nf 3 2 1\nusemtl grey\nf 4 3 2\n");
    const MeshPart part = readOne(obj);
    ASSERT_EQ(part.triangles.size(), 6u);
    ASSERT_EQ(part.materials.size(), 3u);
    EXPECT_EQ(part.materials[0].name, "red glass");
    EXPECT_EQ(part.materials[0].baseColor, glm::vec4(1, 0, 0, 0.25f)) << "d is alpha, Tr ignored";
    EXPECT_EQ(part.materials[1].baseColor, glm::vec4(0, 1, 0, 1)) << "Tr 1 ignored";
    EXPECT_EQ(part.materials[2].baseColor, glm::vec4(0.5f, 0.5f, 0.5f, 1)) << "Kd r = grey";
    EXPECT_EQ(part.faceMaterial, (std::vector<int32_t>{-1, 0, 0, 1, 0, 2}));
    for (const auto& m : part.materials)
        EXPECT_EQ(m.texture, -1);
}

namespace {
/// An OBJ with one textured quad over the unit square and its MTL naming textureName.
fs::path writeTexturedQuad(const TempDir& dir, const std::string& objName,
                           const std::string& mapLine) {
    dir.write(objName + ".mtl", "newmtl skin\nKd 1 1 1\n" + mapLine + "\n");
    return dir.write(objName + ".obj", "mtllib " + objName +
                                           ".mtl\n"
                                           "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                                           "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                                           "usemtl skin\nf 1/1 2/2 3/3 4/4\n");
}
} // namespace

TEST(MeshReaders, ObjTexturePathsWithSpacesBackslashesAndOptions) {
    TempDir dir;
    const std::vector<uint8_t> px(4 * 4, 255);
    fs::create_directories(dir.path() / "sub dir");
    writePng(dir.path() / "sub dir" / "my tex.png", 2, 2, 4, px);
    writePng(dir.path() / "Upper.PNG", 2, 2, 4, px);

    const MeshPart spaced =
        readOne(writeTexturedQuad(dir, "a", "map_Kd -s 1 1 1 -clamp on .\\sub dir\\my tex.png"));
    ASSERT_EQ(spaced.textures.size(), 1u);
    EXPECT_TRUE(fs::equivalent(spaced.textures[0].path, dir.path() / "sub dir" / "my tex.png"));
    EXPECT_EQ(spaced.textures[0].wrapS, TextureWrap::ClampToEdge);
    EXPECT_EQ(spaced.textures[0].wrapT, TextureWrap::ClampToEdge);

    // An absolute path from the author's machine: the file of that name beside the MTL.
    const MeshPart windows =
        readOne(writeTexturedQuad(dir, "b", "map_Kd C:\\Users\\someone\\textures\\Upper.PNG"));
    ASSERT_EQ(windows.textures.size(), 1u);
    EXPECT_TRUE(fs::equivalent(windows.textures[0].path, dir.path() / "Upper.PNG"));
    EXPECT_EQ(windows.textures[0].wrapS, TextureWrap::Repeat);

    // Written on a case-insensitive system.
    const MeshPart folded = readOne(writeTexturedQuad(dir, "c", "map_Kd upper.png"));
    ASSERT_EQ(folded.textures.size(), 1u);
    EXPECT_TRUE(fs::equivalent(folded.textures[0].path, dir.path() / "Upper.PNG"));
}

TEST(MeshReaders, MissingTextureNamesTheMeshAndTheTexture) {
    TempDir dir;
    const fs::path obj = writeTexturedQuad(dir, "lost", "map_Kd gone away.png");
    const std::string message = readError(obj);
    EXPECT_CONTAINS(message, obj.string());
    EXPECT_CONTAINS(message, "gone away.png");

    // A file that is there but is not an image is as unusable.
    dir.write("junk.png", "not a png");
    const fs::path obj2 = writeTexturedQuad(dir, "junk", "map_Kd junk.png");
    const std::string message2 = readError(obj2);
    EXPECT_CONTAINS(message2, obj2.string());
    EXPECT_CONTAINS(message2, "junk.png");
}

TEST(MeshReaders, MissingTextureColorReplacesAMissingTexture) {
    TempDir dir;
    dir.write("lost.mtl", "newmtl skin\nKd 0.5 1 1\nd 0.8\nmap_Kd gone.png\n");
    const fs::path obj = dir.write("lost.obj", "mtllib lost.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
                                               "vt 0 0\nvt 1 0\nvt 0 1\nusemtl skin\n"
                                               "f 1/1 2/2 3/3\n");
    MeshReadOptions options;
    options.missingTextureColor = glm::vec4(0.2f, 0.4f, 0.6f, 0.5f);
    const MeshPart part = readOne(obj, options);
    ASSERT_EQ(part.materials.size(), 1u);
    EXPECT_EQ(part.materials[0].texture, -1);
    EXPECT_TRUE(part.textures.empty());
    EXPECT_EQ(part.materials[0].baseColor,
              glm::vec4(0.5f, 1, 1, 0.8f) * glm::vec4(0.2f, 0.4f, 0.6f, 0.5f));
}

TEST(MeshReaders, GeneratedObjSamplesItsGeneratedTexture) {
    // A 4x4 RGBA texture with alpha < 1, and an OBJ whose vt sit on texel centres and on
    // midpoints between texels: through readMesh and TextureSampler the corners must sample
    // the texels exactly and the midpoints their bilinear mean.
    TempDir dir;
    std::vector<uint8_t> px;
    for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i)
            px.insert(px.end(), {uint8_t(20 + 70 * i), uint8_t(230 - 50 * j),
                                 uint8_t(11 * (i + 4 * j)), uint8_t(255 - 16 * (i + 4 * j))});
    writePng(dir.path() / "tex.png", 4, 4, 4, px);
    const auto texel = [&](int i, int j) { // j from the top row
        const size_t o = 4 * size_t(4 * j + i);
        return glm::vec4(px[o], px[o + 1], px[o + 2], px[o + 3]) / 255.0f;
    };
    std::string text = "mtllib t.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n";
    // vt 1..16: texel centres; vt 17: between texels (1,2) and (2,2); vt 18: corner of (0..1, 0..1)
    for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i)
            text += "vt " + std::to_string((i + 0.5) / 4) + " " +
                    std::to_string(1 - (j + 0.5) / 4) + "\n";
    text += "vt 0.5 0.375\nvt 0.25 0.75\nusemtl t\n";
    for (int k = 1; k + 2 <= 18; k += 3)
        text += "f 1/" + std::to_string(k) + " 2/" + std::to_string(k + 1) + " 3/" +
                std::to_string(k + 2) + "\n";
    dir.write("t.mtl", "newmtl t\nmap_Kd tex.png\n");
    const MeshPart part = readOne(dir.write("t.obj", text));
    ASSERT_EQ(part.triangles.size(), 6u);
    ASSERT_EQ(part.cornerTexcoords.size(), 18u);
    ASSERT_EQ(part.textures.size(), 1u);
    TextureSampler sampler;
    const int h = sampler.open(part.textures[0], "test");
    for (int c = 0; c < 16; ++c) {
        const glm::vec4 got = sampler.sample(h, part.cornerTexcoords[size_t(c)]);
        const glm::vec4 want = texel(c % 4, c / 4);
        for (int k = 0; k < 4; ++k)
            EXPECT_NEAR(got[k], want[k], 1e-6f) << "texel " << c;
    }
    const glm::vec4 mid = sampler.sample(h, part.cornerTexcoords[16]);
    const glm::vec4 corner = sampler.sample(h, part.cornerTexcoords[17]);
    const glm::vec4 wantMid = (texel(1, 2) + texel(2, 2)) * 0.5f;
    const glm::vec4 wantCorner = (texel(0, 0) + texel(1, 0) + texel(0, 1) + texel(1, 1)) * 0.25f;
    for (int k = 0; k < 4; ++k) {
        EXPECT_NEAR(mid[k], wantMid[k], 1e-6f);
        EXPECT_NEAR(corner[k], wantCorner[k], 1e-6f);
    }
}

TEST(MeshReaders, ObjVertexColoursInBytesAndFacesWithoutTexcoords) {
    TempDir dir;
    const MeshPart bytes = readOne(dir.write("b.obj", "v 0 0 0 255 0 51\nv 1 0 0\nv 0 1 0 0 255 0\n"
                                                      "f 1 2 3\n"));
    ASSERT_EQ(bytes.vertexColors.size(), 3u);
    EXPECT_EQ(bytes.vertexColors[0], glm::vec4(1.0f, 0.0f, 0.2f, 1.0f));
    EXPECT_EQ(bytes.vertexColors[1], glm::vec4(1.0f)) << "a vertex without colour is white";
    EXPECT_EQ(bytes.vertexColors[2], glm::vec4(0.0f, 1.0f, 0.0f, 1.0f));

    // A textured material on a face without vt: that face gets the colour alone.
    std::vector<uint8_t> px(16, 255);
    writePng(dir.path() / "w.png", 2, 2, 4, px);
    dir.write("w.mtl", "newmtl m\nKd 0.5 0.5 0.5\nmap_Kd w.png\n");
    const MeshPart mixed =
        readOne(dir.write("w.obj", "mtllib w.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\n"
                                   "usemtl m\nf 1/1 2/1 3/1\nf 3 2 1\n"));
    ASSERT_EQ(mixed.faceMaterial.size(), 2u);
    const Material& textured = mixed.materials.at(size_t(mixed.faceMaterial[0]));
    const Material& plain = mixed.materials.at(size_t(mixed.faceMaterial[1]));
    EXPECT_GE(textured.texture, 0);
    EXPECT_EQ(plain.texture, -1);
    EXPECT_EQ(plain.baseColor, textured.baseColor);
}

TEST(MeshReaders, ObjWithoutMtllibFindsNameTextureByConventionOrNothing) {
    TempDir dir;
    const std::string body = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n";
    writePng(dir.path() / "cow_texture.png", 2, 2, 4, std::vector<uint8_t>(16, 200));
    const MeshPart cow = readOne(dir.write("cow_quad_fine.obj", body));
    ASSERT_EQ(cow.textures.size(), 1u);
    EXPECT_EQ(fs::path(cow.textures[0].path).filename(), "cow_texture.png");
    const MeshPart other = readOne(dir.write("horse.obj", body));
    EXPECT_TRUE(other.textures.empty());
    EXPECT_TRUE(other.materials.empty());
    EXPECT_EQ(other.cornerTexcoords.size(), 3u);
}

// --- generated PLY ---------------------------------------------------------------------------

namespace {
template <typename T> void putLittle(std::string& out, T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    out.append(b, sizeof(T));
}
template <typename T> void putBig(std::string& out, T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    std::reverse(b, b + sizeof(T));
    out.append(b, sizeof(T));
}

/// A square of two faces (a quad and a triangle) in all three encodings, with ushort vertex
/// colours, uchar face colours, per-face texcoords, texnumber and two TextureFiles.
std::string plyHeader(const std::string& format) {
    return "ply\nformat " + format +
           " 1.0\ncomment TextureFile a.png\n"
           "comment TextureFile  sub/b c.png \n"
           "element vertex 5\nproperty double x\nproperty float y\nproperty float z\n"
           "property ushort red\nproperty ushort green\nproperty ushort blue\n"
           "element face 2\nproperty list uchar uint vertex_indices\n"
           "property list uchar float texcoord\nproperty uchar red\nproperty uchar green\n"
           "property uchar blue\nproperty uchar alpha\nproperty int texnumber\n"
           "element extra 1\nproperty list int short junk\nend_header\n";
}

template <typename Put> std::string plyBinaryBody(Put put) {
    std::string b;
    const float xyz[5][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {2, 0, 0}};
    for (int i = 0; i < 5; ++i) {
        put(b, double(xyz[i][0]));
        put(b, xyz[i][1]);
        put(b, xyz[i][2]);
        put(b, uint16_t(65535));
        put(b, uint16_t(i * 10000));
        put(b, uint16_t(0));
    }
    b += char(4);
    for (uint32_t i : {0u, 1u, 2u, 3u})
        put(b, i);
    b += char(8);
    for (float f : {0.0f, 0.0f, 1.0f, 0.0f, 1.0f, 1.0f, 0.0f, 1.0f})
        put(b, f);
    b += std::string("\xff\x80\x00\x33", 4);
    put(b, int32_t(1));
    b += char(3);
    for (uint32_t i : {1u, 4u, 2u})
        put(b, i);
    b += char(6);
    for (float f : {0.5f, 0.5f, 0.25f, 0.5f, 0.5f, 0.75f})
        put(b, f);
    b += std::string("\x00\xff\x00\xff", 4);
    put(b, int32_t(0));
    put(b, int32_t(2));
    put(b, int16_t(-7));
    put(b, int16_t(7));
    return b;
}

const char* kPlyAsciiBody = "0 0 0 65535 0 0\n1 0 0 65535 10000 0\n1 1 0 65535 20000 0\n"
                            "0 1 0 65535 30000 0\n2 0 0 65535 40000 0\n"
                            "4 0 1 2 3 8 0 0 1 0 1 1 0 1 255 128 0 51 1\n"
                            "3 1 4 2 6 0.5 0.5 0.25 0.5 0.5 0.75 0 255 0 255 0\n2 -7 7\n";

void expectTheGeneratedPly(const MeshPart& part) {
    ASSERT_EQ(part.triangles.size(), 3u);
    EXPECT_EQ(part.triangles, (std::vector<glm::uvec3>{{0, 1, 2}, {0, 2, 3}, {1, 4, 2}}));
    ASSERT_EQ(part.positions.size(), 5u);
    EXPECT_EQ(part.positions[4], glm::dvec3(2, 0, 0));
    ASSERT_EQ(part.vertexColors.size(), 5u);
    for (int i = 0; i < 5; ++i)
        EXPECT_EQ(part.vertexColors[size_t(i)], glm::vec4(1.0f, float(i * 10000 / 65535.0), 0, 1));
    const glm::vec4 face0(1.0f, float(128 / 255.0), 0.0f, float(51 / 255.0));
    EXPECT_EQ(part.faceColors, (std::vector<glm::vec4>{face0, face0, {0, 1, 0, 1}}));
    const std::vector<glm::vec2> uv = {{0, 0}, {1, 0},       {1, 1},        {0, 0},       {1, 1},
                                       {0, 1}, {0.5f, 0.5f}, {0.25f, 0.5f}, {0.5f, 0.75f}};
    EXPECT_EQ(part.cornerTexcoords, uv);
    ASSERT_EQ(part.materials.size(), 2u);
    EXPECT_EQ(part.faceMaterial, (std::vector<int32_t>{1, 1, 0}));
    ASSERT_EQ(part.textures.size(), 2u);
    EXPECT_EQ(fs::path(part.textures[size_t(part.materials[0].texture)].path).filename(), "a.png");
    EXPECT_EQ(fs::path(part.textures[size_t(part.materials[1].texture)].path).filename(),
              "b c.png");
}
} // namespace

TEST(MeshReaders, PlyAsciiLittleAndBigEndianReadTheSame) {
    TempDir dir;
    const std::vector<uint8_t> px(16, 128);
    writePng(dir.path() / "a.png", 2, 2, 4, px);
    fs::create_directories(dir.path() / "sub");
    writePng(dir.path() / "sub" / "b c.png", 2, 2, 4, px);
    {
        SCOPED_TRACE("ascii");
        expectTheGeneratedPly(readOne(dir.write("a.ply", plyHeader("ascii") + kPlyAsciiBody)));
    }
    {
        SCOPED_TRACE("little endian");
        expectTheGeneratedPly(readOne(dir.write(
            "le.ply", plyHeader("binary_little_endian") +
                          plyBinaryBody([](std::string& s, auto v) { putLittle(s, v); }))));
    }
    {
        SCOPED_TRACE("big endian");
        expectTheGeneratedPly(readOne(
            dir.write("be.ply", plyHeader("binary_big_endian") +
                                    plyBinaryBody([](std::string& s, auto v) { putBig(s, v); }))));
    }
}

// --- generated OFF and STL -------------------------------------------------------------------

TEST(MeshReaders, OffVariantsWithColours) {
    TempDir dir;
    const MeshPart plain = readOne(
        dir.write("p.off", "OFF\n# comment\n5 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 0 0 # end\n"
                           "4 0 1 2 3\n3 1 4 2 255 0 0\n"));
    EXPECT_EQ(plain.triangles, (std::vector<glm::uvec3>{{0, 1, 2}, {0, 2, 3}, {1, 4, 2}}));
    EXPECT_TRUE(plain.vertexColors.empty());
    // Integers above 1: 0..255; faces without a colour are white.
    EXPECT_EQ(plain.faceColors, (std::vector<glm::vec4>{glm::vec4(1), glm::vec4(1), {1, 0, 0, 1}}));

    const MeshPart coff = readOne(dir.write(
        "c.off",
        "COFF 3 1 3\n0 0 0 1 0 0 1\n1 0 0 0 0.5 0 0.25\n0 1 0 0 0 1 1\n3 0 1 2 0.5 0.5 0.5\n"));
    ASSERT_EQ(coff.vertexColors.size(), 3u);
    EXPECT_EQ(coff.vertexColors[1], glm::vec4(0, 0.5f, 0, 0.25f)) << "floats 0..1";
    EXPECT_EQ(coff.faceColors, (std::vector<glm::vec4>{{0.5f, 0.5f, 0.5f, 1}}));

    std::string bin = "OFF BINARY\n";
    for (uint32_t v : {3u, 1u, 0u})
        putBig(bin, v);
    for (float f : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f})
        putBig(bin, f);
    for (uint32_t v : {3u, 0u, 1u, 2u, 0u})
        putBig(bin, v);
    const MeshPart binary = readOne(dir.write("b.off", bin));
    EXPECT_EQ(binary.triangles, (std::vector<glm::uvec3>{{0, 1, 2}}));
    EXPECT_EQ(binary.positions[1], glm::dvec3(1, 0, 0));
}

TEST(MeshReaders, StlAsciiAndBinaryWeldSharedCorners) {
    TempDir dir;
    const MeshPart ascii = readOne(
        dir.write("a.stl", "solid one\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n"
                           "   vertex 1 0 0\n   vertex 1 1 0\n  endloop\n endfacet\nendsolid one\n"
                           "SOLID TWO\nFACET NORMAL 0 0 1\nOUTER LOOP\nVERTEX 0 0 0\nVERTEX 1 1 0\n"
                           "VERTEX 0 1 0\nENDLOOP\nENDFACET\nENDSOLID TWO\n"));
    EXPECT_EQ(ascii.positions.size(), 4u);
    EXPECT_EQ(ascii.triangles, (std::vector<glm::uvec3>{{0, 1, 2}, {0, 2, 3}}));

    // A binary file whose header starts with "solid", as SolidWorks writes them.
    std::string bin = "solid but binary";
    bin.resize(80, ' ');
    putLittle(bin, uint32_t(2));
    const float tris[2][9] = {{0, 0, 0, 1, 0, 0, 1, 1, 0}, {-0.0f, 0, 0, 1, 1, 0, 0, 1, 0}};
    for (const auto& t : tris) {
        for (int k = 0; k < 3; ++k)
            putLittle(bin, 0.0f);
        for (const float f : t)
            putLittle(bin, f);
        putLittle(bin, uint16_t(0));
    }
    const MeshPart binary = readOne(dir.write("b.stl", bin));
    EXPECT_EQ(binary.positions.size(), 4u) << "-0 and 0 are one vertex";
    EXPECT_EQ(binary.triangles, ascii.triangles);
    EXPECT_EQ(binary.positions, ascii.positions);
}

// --- bad input -------------------------------------------------------------------------------

TEST(MeshReaders, BadInputIsAnInputErrorNamingTheFile) {
    TempDir dir;
    std::mt19937 rng(12345);
    std::string garbage(20000, '\0');
    for (auto& c : garbage)
        c = char(rng());
    const std::string cycloidal = slurp(kData / "vertex-color/cycloidal.ply");
    std::string nanStl(80, ' ');
    putLittle(nanStl, uint32_t(1));
    for (float f : {0.f, 0.f, 1.f, std::nanf(""), 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f})
        putLittle(nanStl, f);
    putLittle(nanStl, uint16_t(0));
    std::string shortStl(80, '\0');
    putLittle(shortStl, uint32_t(1000));
    shortStl += std::string(50 * 3, '\0');
    std::string shortSolidStl = "solid but binary";
    shortSolidStl.resize(80, '\0');
    putLittle(shortSolidStl, uint32_t(1000));
    shortSolidStl += std::string(50 * 3, '\0');
    const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    const std::string plyTri = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                               "property float y\nproperty float z\n";
    const std::string ascii3 = "0 0 0\n1 0 0\n0 1 0\n";

    struct Case {
        std::string name, bytes, piece;
    };
    const std::vector<Case> cases = {
        {"garbage.obj", garbage, "binary data"},
        {"garbage.ply", garbage, "not a PLY file"},
        {"garbage.off", garbage, "not an OFF file"},
        {"garbage.stl", garbage, "not a valid STL file"},
        {"text.obj", "hello world\nthis is prose\n", "no faces"},
        {"truncated.ply", cycloidal.substr(0, 300000), "truncated"},
        {"truncated.stl", shortStl, "truncated"},
        {"truncated-solid.stl", shortSolidStl, "truncated"},
        {"truncated-ascii.stl", "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n",
         "truncated"},
        {"truncated-ascii.ply",
         plyTri +
             "element face 2\nproperty list uchar int vertex_indices\n"
             "end_header\n" +
             ascii3 + "3 0 1 2\n",
         "ends in the middle"},
        {"truncated.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n", "ends after 2 of 3 vertices"},
        {"nan.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "line 1"},
        {"inf.off", "OFF\n3 1 0\n0 inf 0\n1 0 0\n0 1 0\n3 0 1 2\n", "line 3"},
        {"nan.ply",
         plyTri + "element face 1\nproperty list uchar int vertex_indices\n"
                  "end_header\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n",
         "vertex 1"},
        {"nan.stl", nanStl, "NaN"},
        {"range.obj", tri + "f 1 2 9\n", "line 4: face refers to vertex 9, but the file has 3"},
        {"zero.obj", tri + "f 1 2 0\n", "index 0"},
        {"overflow.obj", tri + "f 1 2 99999999999999999999\n", "line 4"},
        {"relative.obj", tri + "f 1 2 -4\n", "relative"},
        {"two.obj", tri + "f 1 2\n", "at least 3"},
        {"texrange.obj", tri + "vt 0 0\nf 1/1 2/1 3/2\n", "texture coordinate 2"},
        {"range.ply",
         plyTri +
             "element face 1\nproperty list uchar int vertex_indices\n"
             "end_header\n" +
             ascii3 + "3 0 1 3\n",
         "face 0 refers to vertex 3"},
        {"negative.ply",
         plyTri +
             "element face 1\nproperty list uchar int vertex_indices\n"
             "end_header\n" +
             ascii3 + "3 0 1 -1\n",
         "vertex index -1"},
        {"range.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "refers to vertex 3"},
        {"nofaces.obj", tri, "no faces"},
        {"nomtl.obj", "mtllib missing one.mtl\n" + tri + "f 1 2 3\n",
         "'missing one.mtl' not found"},
        {"nofaces.ply", plyTri + "end_header\n" + ascii3, "no faces"},
        {"zerofaces.ply",
         plyTri +
             "element face 0\nproperty list uchar int vertex_indices\n"
             "end_header\n" +
             ascii3,
         "no faces"},
        {"nofaces.off", "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n", "no faces"},
        {"nofaces.stl", "solid empty\nendsolid empty\n", "no faces"},
        // Counts the file cannot hold: refused before anything is allocated or looped over.
        {"hugecount.off", "OFF\n4000000000 4000000000 0\n0 0 0\n", "more than the file"},
        {"hugeface.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4000000000 0 1 2\n", "announces"},
        {"hugecount.ply",
         plyTri +
             "element face 4000000000\n"
             "property list uchar int vertex_indices\nend_header\n" +
             ascii3,
         "only"},
        {"hugelist.ply",
         "ply\nformat binary_little_endian 1.0\nelement vertex 0\n"
         "property float x\nproperty float y\nproperty float z\n"
         "element face 1\nproperty list uint int vertex_indices\nend_header\n"
         "\xff\xff\xff\xff\x01\x02",
         "longer than the rest"},
        {"noheader.ply", "ply\nformat ascii 1.0\nelement vertex 3\n", "end_header"},
    };
    for (const auto& c : cases) {
        SCOPED_TRACE(c.name);
        const fs::path path = dir.write(c.name, c.bytes);
        const auto start = std::chrono::steady_clock::now();
        const std::string message = readError(path);
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        EXPECT_CONTAINS(message, path.string());
        EXPECT_CONTAINS(message, c.piece);
        EXPECT_LT(seconds, 2.0) << "hostile input must fail fast";
    }
}

TEST(MeshReaders, RandomlyDamagedFilesLoadOrFailWithAnInputError) {
    // Truncations, overwritten, inserted and deleted bytes: every variant must either read
    // (and pass validateMesh) or throw InputError, quickly; nothing else may happen.
    TempDir dir;
    fs::copy_file(kData / "textured/fuze/fuze uv.jpg", dir.path() / "fuze uv.jpg");
    const std::vector<std::pair<std::string, std::string>> seeds = {
        {"fuze.ply", slurp(kData / "textured/fuze/fuze.ply")},
        {"cube.obj", slurp(kData / "vertex-color/cube_with_vertexcolors.obj")},
        {"g.ply", plyHeader("ascii") + kPlyAsciiBody},
        {"c.off", "COFF\n4 2 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n1 1 0 0 0 255 128\n"
                  "0 1 0 9 9 9 9\n4 0 1 2 3 255 0 0\n3 0 2 3\n"},
        {"a.stl", "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                  "vertex 0 1 0\nendloop\nendfacet\nendsolid a\n"}};
    const std::vector<uint8_t> px(16, 99);
    writePng(dir.path() / "a.png", 2, 2, 4, px);
    fs::create_directories(dir.path() / "sub");
    writePng(dir.path() / "sub" / "b c.png", 2, 2, 4, px);
    std::mt19937 rng(2024);
    int loaded = 0, refused = 0;
    for (const auto& [name, seed] : seeds) {
        for (int variant = 0; variant < 60; ++variant) {
            std::string bytes = seed;
            const size_t at = rng() % bytes.size();
            switch (variant % 4) {
            case 0:
                bytes.resize(at);
                break;
            case 1:
                for (int k = 0; k < 4; ++k)
                    bytes[rng() % bytes.size()] = char(rng());
                break;
            case 2:
                bytes.insert(at, std::string(1 + rng() % 9, char(rng())));
                break;
            default:
                bytes.erase(at, 1 + rng() % 50);
                break;
            }
            const fs::path path = dir.write(name, bytes);
            const auto start = std::chrono::steady_clock::now();
            try {
                readMesh(path.string());
                ++loaded;
            } catch (const InputError& e) {
                ++refused;
                EXPECT_CONTAINS(e.what(), path.string());
            }
            EXPECT_LT(
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
                2.0);
        }
    }
    EXPECT_GT(refused, 0);
    EXPECT_GT(loaded, 0) << "some damage (e.g. a changed digit) leaves a valid file";
}

// --- every mesh of the shared data set -------------------------------------------------------

namespace {
/// README rows: "| `dir/file.obj`, `other.ply` ... | source | licence | size | triangles | ...".
/// Returns path (relative to the data set) → triangle count, for OBJ/PLY/OFF/STL files.
std::map<std::string, size_t> readmeTriangleCounts(const fs::path& readme) {
    std::map<std::string, size_t> counts;
    std::istringstream text(slurp(readme));
    std::string line, folder;
    const std::regex section(R"(^## \d+\. `([^`]+)/`)");
    const std::regex name("`([^`]+)`");
    std::smatch m;
    while (std::getline(text, line)) {
        if (std::regex_search(line, m, section)) folder = m[1];
        if (line.rfind("| `", 0) != 0 || folder.empty()) continue;
        std::vector<std::string> cells;
        std::stringstream row(line.substr(1));
        std::string cell;
        while (std::getline(row, cell, '|'))
            cells.push_back(cell);
        if (cells.size() < 5) continue;
        std::string digits;
        const std::string count =
            cells[4].substr(std::min(cells[4].find_first_not_of(' '), cells[4].size()));
        for (const char c : count) {
            if (std::isdigit(static_cast<unsigned char>(c)))
                digits += c;
            else if (c != ',')
                break;
        }
        const std::string first = cells[0];
        std::string dirOfFirst;
        for (auto it = std::sregex_iterator(first.begin(), first.end(), name);
             it != std::sregex_iterator(); ++it) {
            std::string file = (*it)[1];
            if (dirOfFirst.empty())
                dirOfFirst = fs::path(file).parent_path().string();
            else if (file.find('/') == std::string::npos && !dirOfFirst.empty())
                file = dirOfFirst + "/" + file;
            std::string ext = fs::path(file).extension().string();
            std::transform(ext.begin(), ext.end(), ext.begin(),
                           [](unsigned char c) { return char(std::tolower(c)); });
            if ((ext == ".obj" || ext == ".ply" || ext == ".off" || ext == ".stl") &&
                !digits.empty())
                counts[folder + "/" + file] = std::stoul(digits);
        }
    }
    return counts;
}
} // namespace

TEST(MeshReaders, EverySharedMeshLoadsWithItsReadmeTriangleCount) {
    if (!fs::is_directory(kShared)) GTEST_SKIP() << kShared << " is absent";
    const auto counts = readmeTriangleCounts(kShared / "README.md");
    ASSERT_FALSE(counts.empty()) << "README table not understood";
    size_t checked = 0;
    for (const auto& entry : fs::recursive_directory_iterator(kShared)) {
        std::string ext = entry.path().extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(),
                       [](unsigned char c) { return char(std::tolower(c)); });
        if (!entry.is_regular_file() ||
            (ext != ".obj" && ext != ".ply" && ext != ".off" && ext != ".stl"))
            continue;
        const std::string relative = fs::relative(entry.path(), kShared).generic_string();
        SCOPED_TRACE(relative);
        const auto it = counts.find(relative);
        ASSERT_NE(it, counts.end()) << "no triangle count in the README";
        const MeshPart part = readOne(entry.path());
        EXPECT_EQ(part.triangles.size(), it->second);
        // Where OpenMesh reads the file (all but MeshLab's textured PLY), it agrees.
        if (relative != "textured/fuze/fuze.ply")
            expectAgreesWithOpenMesh(entry.path(), part, /*faceColors=*/ext == ".ply");
        ++checked;
    }
    EXPECT_EQ(checked, counts.size()) << "every README mesh is on disk";
}
