// Tests of the "vrml" mesh reader (plugins/readers/vrml/): every real VRML97 file of
// tests/data/formats/wrl (Xj3D's parse tests, three.js, assimp, Choreonoid, KiCad, with their
// licences), files written here (primitives, transforms, colours, PROTO, gzip), and broken or
// hostile ones (cyclic USE and Inline, NaN, out-of-range indices, deep nesting, bad headers).
#include <metamer/core/Error.h>
#include <metamer/io/MeshReader.h>

#include <OpenImageIO/imageio.h>
#include <glm/geometric.hpp>
#include <gtest/gtest.h>
#include <zlib.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

namespace fs = std::filesystem;
using namespace metamer;

namespace {

const std::string kData = std::string(METAMER_TEST_DATA) + "/formats/wrl";
constexpr double kPi = 3.14159265358979323846;

class VrmlReader : public ::testing::Test {
protected:
    void SetUp() override {
        mDir = fs::temp_directory_path() /
               ("metamer-vrml-test-" + std::to_string(::getpid()) + "-" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::create_directories(mDir);
    }
    void TearDown() override {
        std::error_code ec;
        fs::remove_all(mDir, ec);
    }
    std::string write(const std::string& name, const std::string& body, bool header = true) {
        const std::string path = (mDir / name).string();
        std::ofstream(path, std::ios::binary) << (header ? "#VRML V2.0 utf8\n" : "") << body;
        return path;
    }
    fs::path mDir;
};

void expectInputError(const std::string& path, const std::vector<std::string>& parts,
                      const MeshReadOptions& options = {}) {
    try {
        readMesh(path, options);
        ADD_FAILURE() << path << " was read";
    } catch (const InputError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find(fs::path(path).filename().string()), std::string::npos) << m;
        for (const auto& p : parts)
            EXPECT_NE(m.find(p), std::string::npos) << "'" << p << "' not in: " << m;
    }
}

size_t triangles(const std::vector<MeshPart>& parts) {
    size_t n = 0;
    for (const auto& p : parts)
        n += p.triangles.size();
    return n;
}

/// Signed volume of a closed triangle mesh: positive when the triangles wind outward.
double signedVolume(const MeshPart& p) {
    double v = 0;
    for (const auto& t : p.triangles)
        v += glm::dot(p.positions[t[0]], glm::cross(p.positions[t[1]], p.positions[t[2]])) / 6.0;
    return v;
}

const Material& faceMaterial(const MeshPart& p, size_t f) {
    return p.materials.at(size_t(p.faceMaterial.at(f)));
}

// ---- Real files ----

struct Expected {
    const char* file;
    size_t bodies, triangles;
    int textures;
};

// Triangle counts of IndexedFaceSets and ElevationGrids equal Coin3D 4.0's (an independent
// VRML97 implementation: SoCallbackAction triangle callbacks over SoDB::readAll). Boxes are
// 12 triangles; Spheres are this reader's 128 × 64 grid less the pole slivers (16128).
// Bodies follow the rule "each top-level DEF or Shape". docs/formats.md lists the same figures.
const Expected kFiles[] = {
    {"assimp/HelloWorld.wrl", 1, 16128, 1},
    {"choreonoid/AizuSpider/CHASSIS.wrl", 55, 2340, 0},
    {"choreonoid/WRS2018/CarBodyBase.wrl", 1, 1994, 0},
    {"choreonoid/WRS2018/RedCarBody.wrl", 2, 4738, 0},
    {"choreonoid/WRS2018/RedCarBodySurface.wrl", 1, 2744, 0},
    {"kicad3Dmodels/RESAD780W55L630D240B.wrl", 20, 2968, 0},
    {"kicad3Dmodels/RESC3216x66_EIA1206_METRIC3216.wrl", 84, 212, 0},
    {"threejs/pixelTexture.wrl", 4, 8, 3},
    {"xj3d/parsetest/Appearance/Texture-non2.wrl", 1, 12, 1},
    {"xj3d/parsetest/Appearance/Texture-png.wrl", 1, 12, 1},
    {"xj3d/parsetest/Appearance/app-02-material.wrl", 2, 24, 0},
    {"xj3d/parsetest/Appearance/app-03-defaultTextureMapping.wrl", 1, 12, 1},
    {"xj3d/parsetest/Appearance/app-04-TextureTransform.wrl", 1, 2, 1},
    {"xj3d/parsetest/Appearance/pixeltexture.wrl", 1, 12, 1},
    {"xj3d/parsetest/Appearance/textured-box.wrl", 1, 12, 1},
    {"xj3d/parsetest/Appearance/textured-sphere.wrl", 1, 16128, 1},
    {"xj3d/parsetest/error_handling/double_def.wrl", 1, 12, 0},
    {"xj3d/parsetest/external/inlined_boxes.wrl", 3, 36, 0},
    {"xj3d/parsetest/external/relativeurl.wrl", 4, 48, 1},
    {"xj3d/parsetest/geometry/ElevationGrid-Color-CPF.wrl", 1, 24, 0},
    {"xj3d/parsetest/geometry/ElevationGrid-Color.wrl", 1, 12, 0},
    {"xj3d/parsetest/geometry/ElevationGrid-Texture.wrl", 1, 24, 1},
    {"xj3d/parsetest/geometry/ifs-concave.wrl", 2, 7, 1},
    {"xj3d/parsetest/proto/geoprop-color.wrl", 2, 12, 0},
};

TEST_F(VrmlReader, EveryRealFileReadsWithIndependentCounts) {
    for (const Expected& e : kFiles) {
        SCOPED_TRACE(e.file);
        const auto parts = readMesh(kData + "/" + e.file);
        EXPECT_EQ(parts.size(), e.bodies);
        EXPECT_EQ(triangles(parts), e.triangles);
        std::set<std::string> textures;
        for (const auto& p : parts)
            for (const auto& t : p.textures)
                textures.insert(t.path);
        EXPECT_EQ(int(textures.size()), e.textures);
    }
}

TEST_F(VrmlReader, FilesWithoutSurfacesOrWithMissingTexturesAreInputErrors) {
    // Lines, points and Text only (and an empty scene): nothing to print.
    for (const char* f :
         {"xj3d/parsetest/geometry/ils-01.wrl", "xj3d/parsetest/geometry/pointset-color.wrl",
          "xj3d/parsetest/geometry/text/chinese1-bom.wrl", "malformed/xj3d/vrml97/empty2.wrl"})
        expectInputError(kData + "/" + f, {"no surfaces"});
    // missing-texture.wrl names missing.jpg on purpose.
    const std::string missing = kData + "/xj3d/parsetest/Appearance/missing-texture.wrl";
    expectInputError(missing, {"missing.jpg", "not found"});
    MeshReadOptions o;
    o.missingTextureColor = glm::vec4(0.5f, 0.5f, 0.5f, 1.0f);
    const auto parts = readMesh(missing, o);
    EXPECT_EQ(triangles(parts), 4u);
}

TEST_F(VrmlReader, MalformedFilesAreRefusedWithTheLine) {
    const std::pair<const char*, const char*> cases[] = {
        {"error_handling/bad_field_name.wrl", "Shape has no field 'apperance'"},
        {"error_handling/bad_field_name2.wrl", "Material has no field 'diffColor'"},
        {"error_handling/bad_field_value.wrl", "translation needs 3 numbers"},
        {"error_handling/non_child_root.wrl", "Appearance cannot stand at the top level"},
        {"vrml97/bad_header1.wrl", "not a VRML97 file"},
        {"vrml97/bad_header2.wrl", "not a VRML97 file"},
        {"vrml97/bad_header5.wrl", "not a VRML97 file"},
    };
    for (const auto& [file, why] : cases) {
        SCOPED_TRACE(file);
        expectInputError(kData + "/malformed/xj3d/" + file, {why, "line "});
    }
}

// ---- Colour ----

TEST_F(VrmlReader, MaterialTransparencyIsTranslucency) {
    const auto parts = readMesh(kData + "/xj3d/parsetest/Appearance/app-02-material.wrl");
    ASSERT_EQ(parts.size(), 2u);
    EXPECT_EQ(faceMaterial(parts[0], 0).baseColor, glm::vec4(1, 0, 0, 1));
    const glm::vec4 c = faceMaterial(parts[1], 0).baseColor;
    EXPECT_FLOAT_EQ(c.g, 1.0f);
    EXPECT_FLOAT_EQ(c.b, 0.1f);
    EXPECT_NEAR(c.a, 0.2f, 1e-6); // transparency 0.8
}

TEST_F(VrmlReader, ColorNodePerVertexAndPerFace) {
    // ifs-concave: the second shape's corners 6 8 7 10 9 take colours 0..4 by colorIndex.
    const auto parts = readMesh(kData + "/xj3d/parsetest/geometry/ifs-concave.wrl");
    const MeshPart& p = parts.at(1);
    ASSERT_EQ(p.vertexColors.size(), p.positions.size());
    const std::pair<glm::dvec3, glm::vec4> expected[] = {{{-2, 1, 0}, {0, 1, 0, 1}},
                                                         {{2, 1, 0}, {1, 0, 0, 1}},
                                                         {{0, 2, 0}, {0, 0, 1, 1}},
                                                         {{2, 3, 0}, {1, 1, 0, 1}},
                                                         {{-2, 3, 0}, {0, 1, 1, 1}}};
    for (const auto& [pos, color] : expected) {
        bool found = false;
        for (size_t i = 0; i < p.positions.size(); ++i)
            if (p.positions[i] == pos) {
                EXPECT_EQ(p.vertexColors[i], color);
                found = true;
            }
        EXPECT_TRUE(found);
    }
    // The concave pentagon (convex FALSE) is ear-clipped: its area is kept.
    double area = 0;
    for (const auto& t : p.triangles)
        area += glm::length(glm::cross(p.positions[t[1]] - p.positions[t[0]],
                                       p.positions[t[2]] - p.positions[t[0]])) /
                2;
    // Shoelace of (-2,1) (2,1) (0,2) (2,3) (-2,3): 6.
    EXPECT_NEAR(area, 6.0, 1e-12);
    // ElevationGrid-Color-CPF: per-face colours (colorPerVertex FALSE), both triangles of a
    // quad the same.
    const auto eg = readMesh(kData + "/xj3d/parsetest/geometry/ElevationGrid-Color-CPF.wrl");
    const MeshPart& g = eg.at(0);
    ASSERT_EQ(g.faceColors.size(), g.triangles.size());
    for (size_t f = 0; f < g.triangles.size(); f += 2)
        EXPECT_EQ(g.faceColors[f], g.faceColors[f + 1]);
}

TEST_F(VrmlReader, PixelTexturesBecomeImagesAndTheirAlphaWins) {
    const auto parts = readMesh(kData + "/threejs/pixelTexture.wrl");
    ASSERT_EQ(parts.size(), 4u);
    // 1-component texture: it multiplies diffuseColor .7 .7 .7.
    EXPECT_NEAR(faceMaterial(parts[0], 0).baseColor.r, 0.7f, 1e-6);
    // 4-component texture "2 2 4 0xFFFFFF00 0xAAAAAAA0 0xDDDDDDA0 0x000000AA" with Material
    // transparency 1.0: the texture's alpha is A (the factor's A is 1), RGB white.
    const Material& m = faceMaterial(parts[2], 0);
    EXPECT_EQ(m.baseColor, glm::vec4(1.0f));
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1); // the bytes as stored, not premultiplied
    auto in = OIIO::ImageInput::open(parts[2].textures.at(size_t(m.texture)).path, &config);
    ASSERT_TRUE(in);
    ASSERT_EQ(in->spec().nchannels, 4);
    std::vector<unsigned char> px(16);
    ASSERT_TRUE(in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, px.data()));
    // VRML's first row is the bottom one: the PNG's top row is 0xDDDDDDA0 0x000000AA.
    const unsigned char want[16] = {0xDD, 0xDD, 0xDD, 0xA0, 0x00, 0x00, 0x00, 0xAA,
                                    0xFF, 0xFF, 0xFF, 0x00, 0xAA, 0xAA, 0xAA, 0xA0};
    for (int i = 0; i < 16; ++i)
        EXPECT_EQ(px[size_t(i)], want[i]) << i;
    // repeatS/repeatT FALSE clamp.
    const MeshPart& clamp = parts[3];
    EXPECT_EQ(clamp.textures.at(0).wrapS, TextureWrap::ClampToEdge);
    EXPECT_EQ(clamp.textures.at(0).wrapT, TextureWrap::ClampToEdge);
}

TEST_F(VrmlReader, TextureTransformAndDefaultMapping) {
    // app-04: texCoord (3, 0) at point (1, -1, 0), TextureTransform scale 2 2, rotation 0.5:
    // Tc' = S·R·Tc.
    const auto tt = readMesh(kData + "/xj3d/parsetest/Appearance/app-04-TextureTransform.wrl");
    const MeshPart& p = tt.at(0);
    bool found = false;
    for (size_t f = 0; f < p.triangles.size(); ++f)
        for (int k = 0; k < 3; ++k)
            if (p.positions[p.triangles[f][k]] == glm::dvec3(1, -1, 0)) {
                const glm::vec2 uv = p.cornerTexcoords[3 * f + size_t(k)];
                EXPECT_NEAR(uv.x, 6 * std::cos(0.5), 1e-5);
                EXPECT_NEAR(uv.y, 6 * std::sin(0.5), 1e-5);
                found = true;
            }
    EXPECT_TRUE(found);
    // app-03: no texCoord; the box is 4 × 3 × 2, so s = (x + 2) / 4 and t = (y + 1.5) / 4.
    const auto dm = readMesh(kData + "/xj3d/parsetest/Appearance/app-03-defaultTextureMapping.wrl");
    const MeshPart& q = dm.at(0);
    for (size_t f = 0; f < q.triangles.size(); ++f)
        for (int k = 0; k < 3; ++k) {
            const glm::dvec3 v = q.positions[q.triangles[f][k]];
            const glm::vec2 uv = q.cornerTexcoords[3 * f + size_t(k)];
            EXPECT_NEAR(uv.x, (v.x + 2) / 4, 1e-6);
            EXPECT_NEAR(uv.y, (v.y + 1.5) / 4, 1e-6);
        }
}

// ---- Geometry ----

TEST_F(VrmlReader, PrimitivesAreClosedOutwardAndTheRightSize) {
    const std::string path = write("prims.wrl", R"(
        DEF B Shape { geometry Box { size 2 4 6 } }
        DEF S Shape { geometry Sphere { radius 2 } }
        DEF C Shape { geometry Cylinder { radius 1 height 3 } }
        DEF K Shape { geometry Cone { bottomRadius 1 height 3 } }
    )");
    const auto parts = readMesh(path);
    ASSERT_EQ(parts.size(), 4u);
    EXPECT_EQ(parts[0].name, "B");
    EXPECT_NEAR(signedVolume(parts[0]), 48.0, 1e-9);
    // Polyhedra inscribed in the true shapes: slightly less than the exact volume. The sphere's
    // flat faces lie within 6·10⁻⁴ r of it (a quad's diagonal spans √2 · π/64), so its volume
    // is short by less than 3 × that; the round sides' chords by 1 − cos(π/128) < 3·10⁻⁴ r.
    const double sphere = 4.0 / 3.0 * kPi * 8, cyl = kPi * 3, cone = kPi * 3 / 3;
    EXPECT_LT(signedVolume(parts[1]), sphere);
    EXPECT_GT(signedVolume(parts[1]), sphere * (1 - 1.8e-3));
    for (const auto& t : parts[1].triangles) {
        const glm::dvec3 centroid =
            (parts[1].positions[t[0]] + parts[1].positions[t[1]] + parts[1].positions[t[2]]) / 3.0;
        EXPECT_GT(glm::length(centroid), 2.0 * (1 - 6e-4));
    }
    EXPECT_LT(signedVolume(parts[2]), cyl);
    EXPECT_GT(signedVolume(parts[2]), cyl * (1 - 1e-3));
    EXPECT_LT(signedVolume(parts[3]), cone);
    EXPECT_GT(signedVolume(parts[3]), cone * (1 - 1e-3));
    for (const auto& v : parts[1].positions)
        EXPECT_NEAR(glm::length(v), 2.0, 1e-12);
}

TEST_F(VrmlReader, ExtrusionsSweepTheCrossSectionAlongTheSpine) {
    // The default Extrusion is the square [-1, 1]² swept from y = 0 to 1: a 2 × 1 × 2 box. A
    // circle of radius 0.25 swept around a closed circular spine of radius 2 is a torus:
    // Pappus gives 2π·2 · π·0.25² (the inscribed polygons a little less).
    std::string ring, spine;
    for (int k = 0; k < 32; ++k) {
        const double a = 2 * kPi * k / 32;
        ring +=
            std::to_string(0.25 * std::cos(a)) + " " + std::to_string(-0.25 * std::sin(a)) + ", ";
        spine += std::to_string(2 * std::cos(a)) + " 0 " + std::to_string(2 * std::sin(a)) + ", ";
    }
    // Closing points exactly equal to the first ones, as VRML writers do.
    ring += "0.25 0";
    spine += "2 0 0";
    const std::string path =
        write("ext.wrl", "DEF Box Shape { geometry Extrusion { } }\nDEF Torus Shape { geometry "
                         "Extrusion { crossSection [ " +
                             ring + " ] spine [ " + spine + " ] } }\n");
    const auto parts = readMesh(path);
    ASSERT_EQ(parts.size(), 2u);
    EXPECT_NEAR(signedVolume(parts[0]), 4.0, 1e-12);
    const double torus = 2 * kPi * 2 * kPi * 0.0625;
    EXPECT_GT(signedVolume(parts[1]), torus * 0.98);
    EXPECT_LT(signedVolume(parts[1]), torus);
    for (const auto& v : parts[1].positions) {
        const double r = std::hypot(std::hypot(v.x, v.z) - 2.0, v.y);
        EXPECT_NEAR(r, 0.25, 1e-5);
    }
}

TEST_F(VrmlReader, TransformsNestAndMirroringKeepsTrianglesOutward) {
    const std::string path = write("xf.wrl", R"(
        DEF T Transform { translation 10 0 0 rotation 0 0 1 1.5707963267948966
          children Transform { scale 2 1 1 children Shape { geometry Box { size 1 1 1 } } } }
        DEF M Transform { scale -1 1 1 children Shape { geometry Box { size 1 2 3 } } }
    )");
    const auto parts = readMesh(path);
    ASSERT_EQ(parts.size(), 2u);
    // T · R(90° about z) · S(2,1,1): the box's x extent 2 becomes y, centred at (10, 0, 0).
    glm::dvec3 lo(1e9), hi(-1e9);
    for (const auto& v : parts[0].positions) {
        lo = glm::min(lo, v);
        hi = glm::max(hi, v);
    }
    EXPECT_NEAR(lo.x, 9.5, 1e-12);
    EXPECT_NEAR(hi.x, 10.5, 1e-12);
    EXPECT_NEAR(lo.y, -1.0, 1e-12);
    EXPECT_NEAR(hi.y, 1.0, 1e-12);
    EXPECT_NEAR(signedVolume(parts[0]), 2.0, 1e-9);
    EXPECT_NEAR(signedVolume(parts[1]), 6.0, 1e-9) << "mirrored, still outward";
}

TEST_F(VrmlReader, DefUseProtoAndCcw) {
    const std::string path = write("use.wrl", R"(
        PROTO Tri [ field SFVec3f p 0 0 1 ] {
          IndexedFaceSet { coord Coordinate { point [ 0 0 0, 1 0 0, 0 1 0, 0 0 1 ] }
                           coordIndex [ 0 2 1 -1 0 1 3 -1 0 3 2 -1 1 2 3 ] }
        }
        DEF A Shape { geometry DEF G Tri { } }
        DEF B Transform { translation 5 0 0 children Shape { geometry USE G } }
        DEF C Shape { geometry IndexedFaceSet { ccw FALSE
            coord Coordinate { point [ 0 0 0, 1 0 0, 0 1 0, 0 0 1 ] }
            coordIndex [ 0 1 2 -1 0 3 1 -1 0 2 3 -1 1 3 2 ] } }
    )");
    const auto parts = readMesh(path);
    ASSERT_EQ(parts.size(), 3u);
    EXPECT_NEAR(signedVolume(parts[0]), 1.0 / 6.0, 1e-12);
    EXPECT_NEAR(signedVolume(parts[1]), 1.0 / 6.0, 1e-12);
    EXPECT_EQ(parts[1].positions[0], glm::dvec3(5, 0, 0));
    EXPECT_NEAR(signedVolume(parts[2]), 1.0 / 6.0, 1e-12) << "ccw FALSE reversed";
}

TEST_F(VrmlReader, GzipCompressedFilesRead) {
    std::ifstream in(kData + "/xj3d/parsetest/external/inlined_boxes.wrl", std::ios::binary);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    for (const char* name : {"boxes.wrl.gz", "boxes.wrz"}) {
        const std::string path = (mDir / name).string();
        gzFile gz = gzopen(path.c_str(), "wb");
        gzwrite(gz, text.data(), unsigned(text.size()));
        gzclose(gz);
        const auto parts = readMesh(path);
        EXPECT_EQ(parts.size(), 3u) << name;
        EXPECT_EQ(triangles(parts), 36u) << name;
    }
    // A truncated stream.
    std::ifstream gin((mDir / "boxes.wrz").string(), std::ios::binary);
    std::string gz((std::istreambuf_iterator<char>(gin)), std::istreambuf_iterator<char>());
    const std::string cut = (mDir / "cut.wrz").string();
    std::ofstream(cut, std::ios::binary).write(gz.data(), std::streamsize(gz.size() / 2));
    expectInputError(cut, {"gzip", "truncated"});
}

TEST_F(VrmlReader, MergePartsGivesOnePart) {
    MeshReadOptions o;
    o.splitParts = false;
    const auto parts = readMesh(kData + "/choreonoid/AizuSpider/CHASSIS.wrl", o);
    ASSERT_EQ(parts.size(), 1u);
    EXPECT_EQ(parts[0].triangles.size(), 2340u);
    EXPECT_EQ(parts[0].name, "CHASSIS");
}

// ---- Hostile input ----

TEST_F(VrmlReader, CyclesNanIndicesAndDepthAreRefused) {
    expectInputError(write("selfuse.wrl", "DEF A Group { children [ USE A ] }\n"),
                     {"cyclic USE", "line 2"});
    expectInputError(write("undef.wrl", "Group { children [ USE Nope ] }\n"), {"USE Nope"});
    write("b.wrl", "Inline { url \"a.wrl\" }\n");
    expectInputError(write("a.wrl", "Inline { url \"b.wrl\" }\n"), {"cyclic Inline"});
    expectInputError(write("nan.wrl",
                           "Shape { geometry IndexedFaceSet { coord Coordinate { "
                           "point [ 0 0 0, 1 0 0, nan 1 0 ] } coordIndex [ 0 1 2 ] } }\n"),
                     {"nan"});
    expectInputError(write("inf.wrl",
                           "Shape { geometry IndexedFaceSet { coord Coordinate { "
                           "point [ 0 0 0, 1 0 0, 1e999 1 0 ] } coordIndex [ 0 1 2 ] } }\n"),
                     {"1e999", "out of range"});
    expectInputError(write("oob.wrl", "Shape { geometry IndexedFaceSet { coord Coordinate { "
                                      "point [ 0 0 0, 1 0 0, 0 1 0 ] } coordIndex [ 0 1 7 ] } }\n"),
                     {"coordIndex 2 is 7", "3 points"});
    expectInputError(write("coloob.wrl",
                           "Shape { geometry IndexedFaceSet { coord Coordinate { point [ 0 0 0, "
                           "1 0 0, 0 1 0 ] } coordIndex [ 0 1 2 ] color Color { color [ 1 0 0 ] } "
                           "colorIndex [ 0 0 4 ] } }\n"),
                     {"colour 4", "1 colours"});
    expectInputError(write("pix.wrl", "Shape { appearance Appearance { texture PixelTexture { "
                                      "image 1000 1000 3 0xFF } } geometry Box {} }\n"),
                     {"1000×1000 pixels", "holds 1"});
    std::string deep;
    for (int i = 0; i < 5000; ++i)
        deep += "Group { children [ ";
    for (int i = 0; i < 5000; ++i)
        deep += "] } ";
    expectInputError(write("deep.wrl", deep), {"deeper than 256"});
    expectInputError(write("unknown.wrl", "Shape { geometry Teapot { } }\n"),
                     {"unknown node type 'Teapot'"});
    expectInputError(write("v1.wrl", "#VRML V1.0 ascii\nSeparator { }\n", false), {"VRML 1.0"});
    expectInputError(write("str.wrl", "WorldInfo { title \"never closed }\n"), {"never closed"});
    expectInputError(write("bin.wrl", std::string("Group {\0\x01 }", 11)), {"control byte"});
}

TEST_F(VrmlReader, UseExpansionIsBounded) {
    // Each level uses the one below twice: 2^30 instances of one Group.
    std::string text = "DEF L0 Group { }\n";
    for (int i = 1; i <= 30; ++i)
        text += "DEF L" + std::to_string(i) + " Group { children [ USE L" + std::to_string(i - 1) +
                " USE L" + std::to_string(i - 1) + " ] }\n";
    expectInputError(write("fanout.wrl", text), {"10 million node instances"});
}

TEST_F(VrmlReader, ProtoRecursionAndExpansionAreBounded) {
    expectInputError(write("rec.wrl", "PROTO P [] { Group { children [ P {} ] } }\nP {}\n"),
                     {"deeper than 256"});
    std::string chain = "PROTO P0 [] { Shape { geometry Box {} } }\n";
    for (int i = 1; i <= 20; ++i)
        chain += "PROTO P" + std::to_string(i) + " [] { Group { children [ P" +
                 std::to_string(i - 1) + " {} P" + std::to_string(i - 1) + " {} ] } }\n";
    chain += "P20 {}\n";
    expectInputError(write("fan.wrl", chain), {"PROTO instances"});
}

} // namespace
