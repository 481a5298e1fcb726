// Tests of the "3mf" mesh reader (plugins/readers/threemf/): every real file of
// tests/data/formats/3mf (the 3MF Consortium's samples and conformance files, lib3mf's and
// trimesh's test files, with their licences), packages made here (zip bombs, XXE, billion
// laughs, unknown required extensions, NaN, missing textures), and the conformance MUSTFAIL set.
#include <metamer/core/Error.h>
#include <metamer/io/MeshReader.h>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <zip.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

namespace fs = std::filesystem;
using namespace metamer;

namespace {

const std::string kData = std::string(METAMER_TEST_DATA) + "/formats/3mf";
const std::string kShared = std::string(METAMER_SOURCE_DIR) + "/../shared/data/meshes/3mf";

const char* const kCore = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02";
const char* const kMat = "http://schemas.microsoft.com/3dmanufacturing/material/2015/02";

class ThreeMfReader : public ::testing::Test {
protected:
    void SetUp() override {
        mDir = fs::temp_directory_path() /
               ("metamer-3mf-test-" + std::to_string(::getpid()) + "-" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::create_directories(mDir);
    }
    void TearDown() override {
        std::error_code ec;
        fs::remove_all(mDir, ec);
    }

    /// Writes a zip with the given entries (name → bytes), deflated.
    std::string makeZip(const std::string& name,
                        const std::map<std::string, std::string>& entries) {
        const std::string path = (mDir / name).string();
        int err = 0;
        zip_t* z = zip_open(path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &err);
        EXPECT_NE(z, nullptr);
        for (const auto& [entry, bytes] : entries) {
            zip_source_t* src = zip_source_buffer(z, bytes.data(), bytes.size(), 0);
            const zip_int64_t i = zip_file_add(z, entry.c_str(), src, ZIP_FL_OVERWRITE);
            EXPECT_GE(i, 0);
            zip_set_file_compression(z, zip_uint64_t(i), ZIP_CM_DEFLATE, 9);
        }
        EXPECT_EQ(zip_close(z), 0);
        return path;
    }

    /// A minimal 3MF package around one model part.
    std::string makePackage(const std::string& name, const std::string& model,
                            std::map<std::string, std::string> extra = {}) {
        extra["[Content_Types].xml"] =
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?><Types xmlns=\"http://schemas."
            "openxmlformats.org/package/2006/content-types\"><Default Extension=\"model\" "
            "ContentType=\"application/vnd.ms-package.3dmanufacturing-3dmodel+xml\"/></Types>";
        extra["_rels/.rels"] =
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?><Relationships xmlns=\"http://schemas."
            "openxmlformats.org/package/2006/relationships\"><Relationship Target=\"/3D/"
            "3dmodel.model\" Id=\"rel0\" Type=\"http://schemas.microsoft.com/3dmanufacturing/"
            "2013/01/3dmodel\"/></Relationships>";
        extra["3D/3dmodel.model"] = model;
        return makeZip(name, extra);
    }

    fs::path mDir;
};

/// A tetrahedron model; `vertexExtra` replaces the first vertex's x, `head` goes before
/// <model>, `attrs` onto it, `resources` before the object, `objectAttrs` onto the object.
std::string tetra(const std::string& head = "", const std::string& attrs = "",
                  const std::string& resources = "", const std::string& objectAttrs = "",
                  const std::string& firstX = "0", const std::string& triangleAttrs = "") {
    return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>" + head + "<model unit=\"millimeter\" " +
           "xmlns=\"" + kCore + "\" xmlns:m=\"" + kMat + "\" " + attrs + "><resources>" +
           resources + "<object id=\"1\" type=\"model\" " + objectAttrs +
           "><mesh><vertices><vertex x=\"" + firstX +
           "\" y=\"0\" z=\"0\"/><vertex x=\"10\" y=\"0\" z=\"0\"/><vertex x=\"0\" y=\"10\" "
           "z=\"0\"/><vertex x=\"0\" y=\"0\" z=\"10\"/></vertices><triangles>"
           "<triangle v1=\"0\" v2=\"2\" v3=\"1\" " +
           triangleAttrs +
           "/>"
           "<triangle v1=\"0\" v2=\"1\" v3=\"3\"/><triangle v1=\"0\" v2=\"3\" v3=\"2\"/>"
           "<triangle v1=\"1\" v2=\"2\" v3=\"3\"/></triangles></mesh></object></resources>"
           "<build><item objectid=\"1\"/></build></model>";
}

void expectInputError(const std::string& path, const std::vector<std::string>& parts,
                      const MeshReadOptions& options = {}) {
    try {
        readMesh(path, options);
        ADD_FAILURE() << path << " was read";
    } catch (const InputError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find(path), std::string::npos) << m;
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

size_t texturedTriangles(const MeshPart& p) {
    size_t n = 0;
    for (size_t f = 0; f < p.faceMaterial.size(); ++f)
        n += p.faceMaterial[f] >= 0 && p.materials[size_t(p.faceMaterial[f])].texture >= 0;
    return n;
}

glm::vec4 cornerColor(const MeshPart& p, size_t face, int corner) {
    return p.vertexColors.at(p.triangles[face][corner]);
}

// ---- Real files ----

struct Expected {
    const char* file;
    size_t bodies, triangles;
    int textures; ///< distinct texture images over all bodies
};

// Bodies and triangles (components expanded) were counted independently of the reader with
// Python's zipfile and ElementTree over the build items; textures are the texture2d parts the
// triangles use. docs/formats.md lists the same figures.
const Expected kFiles[] = {
    {"3mf-samples/MUSTPASS_Chapter2.1_PartsRelationships.3mf", 1, 12, 6},
    {"3mf-samples/MUSTPASS_Chapter2.3a_IgnorableMarkup.3mf", 1, 12, 0},
    {"3mf-samples/MUSTPASS_Chapter4.2_Components.3mf", 1, 60, 0},
    {"3mf-samples/MUSTPASS_Chapter5.1a_MaterialResources_CompositeAndMultiProperties.3mf", 1, 12,
     1},
    {"3mf-samples/MUSTPASS_Chapter5.1b_MaterialResources_MultiObjects_CompositeAndMultiProperties"
     ".3mf",
     2, 24, 1},
    {"3mf-samples/MUSTPASS_Chapter5.1c_MaterialResources_sRGB_RGB_Colors.3mf", 1, 12, 0},
    {"3mf-samples/multiple_cylinders.3mf", 6, 528, 0},
    {"3mf-samples/multiprop-opaque.3mf", 1, 12, 1},
    {"3mf-samples/pyramid_vertexcolor.3mf", 1, 4, 0},
    {"3mf-samples/rhombicuboctahedron_color.3mf", 1, 44, 0},
    {"3mf-samples/sphere_logo.3mf", 1, 3032, 1},
    {"lib3mf/3mfbase4_Mesh1.3mf", 2, 7486, 0},
    {"lib3mf/3mfbase9_ladybug.3mf", 1, 1860, 1},
    {"lib3mf/Material_093.3mf", 1, 4300, 0},
    {"lib3mf/PyramidWithProperties.3mf", 1, 12, 0},
    {"lib3mf/Texture.3mf", 1, 1346, 1},
    {"lib3mf/Texture_093.3mf", 1, 5072, 2},
    {"lib3mf/texcube.3mf", 1, 12, 1},
    {"lib3mf/texturecube_with_EscapeCharacters.3mf", 1, 12, 6},
    {"trimesh/P_XPM_0331_01.3mf", 1, 6, 1},
    {"trimesh/cube_and_sphere_same_name.3mf", 2, 5132, 0},
    {"trimesh/featuretype.3MF", 1, 2208, 0},
};

TEST_F(ThreeMfReader, EveryRealFileReadsWithIndependentCounts) {
    for (const Expected& e : kFiles) {
        SCOPED_TRACE(e.file);
        const auto parts = readMesh(kData + "/" + e.file);
        EXPECT_EQ(parts.size(), e.bodies);
        EXPECT_EQ(triangles(parts), e.triangles);
        std::set<std::string> textures;
        for (const auto& p : parts)
            for (const auto& m : p.materials)
                if (m.texture >= 0) textures.insert(p.textures[size_t(m.texture)].path);
        EXPECT_EQ(int(textures.size()), e.textures);
        for (const auto& t : textures)
            EXPECT_TRUE(fs::is_regular_file(t)) << t;
    }
}

// The three larger files stay in the shared set only (not copied into the repository).
TEST_F(ThreeMfReader, LargerSharedFilesRead) {
    if (!fs::is_directory(kShared)) GTEST_SKIP() << kShared << " is absent";
    const Expected shared[] = {{"lib3mf/3mfbase14_materialandcolor2.3mf", 3, 26342, 1},
                               {"lib3mf/P_XXM_0519_01.3mf", 1, 12, 1},
                               {"3mf-samples/multiprop-metallic.3mf", 1, 12, 1}};
    for (const Expected& e : shared) {
        SCOPED_TRACE(e.file);
        const auto parts = readMesh(kShared + "/" + e.file);
        EXPECT_EQ(parts.size(), e.bodies);
        EXPECT_EQ(triangles(parts), e.triangles);
    }
    // 3mfbase14: the texture part is named 0000.texture; only the third body is textured, 5011
    // of its triangles (lib3mf's own property count).
    const auto parts = readMesh(kShared + "/lib3mf/3mfbase14_materialandcolor2.3mf");
    EXPECT_EQ(texturedTriangles(parts[2]), 5011u);
}

TEST_F(ThreeMfReader, PerVertexColorgroupColours) {
    // pyramid_vertexcolor: colorgroup #FF0000, #0000FF, #00FF00, #FFFFFF; triangle 0 is
    // p1 p2 p3 = 0 1 2, triangle 1 is 2 1 3.
    const auto parts = readMesh(kData + "/3mf-samples/pyramid_vertexcolor.3mf");
    ASSERT_EQ(parts.size(), 1u);
    const MeshPart& p = parts[0];
    EXPECT_EQ(cornerColor(p, 0, 0), glm::vec4(1, 0, 0, 1));
    EXPECT_EQ(cornerColor(p, 0, 1), glm::vec4(0, 0, 1, 1));
    EXPECT_EQ(cornerColor(p, 0, 2), glm::vec4(0, 1, 0, 1));
    EXPECT_EQ(cornerColor(p, 1, 0), glm::vec4(0, 1, 0, 1));
    EXPECT_EQ(cornerColor(p, 1, 2), glm::vec4(1, 1, 1, 1));
    EXPECT_TRUE(p.cornerTexcoords.empty());
}

TEST_F(ThreeMfReader, BaseMaterialsWithAndWithoutAlphaAndObjectDefault) {
    // 5.1c: base 0 = #0000FFFF, base 1 = #FF0000 (no alpha: opaque); the object's default is
    // pindex 0; triangle 0 has no pid (→ default), triangle 1 has p1 = 1.
    const auto parts =
        readMesh(kData + "/3mf-samples/MUSTPASS_Chapter5.1c_MaterialResources_sRGB_RGB_Colors.3mf");
    const MeshPart& p = parts.at(0);
    for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(cornerColor(p, 0, k), glm::vec4(0, 0, 1, 1));
        EXPECT_EQ(cornerColor(p, 1, k), glm::vec4(1, 0, 0, 1));
        EXPECT_EQ(cornerColor(p, 5, k), glm::vec4(0, 0, 1, 1));
    }
    // featuretype.3MF: displaycolor alpha 00 reads as A = 0 (fully translucent).
    const auto ft = readMesh(kData + "/trimesh/featuretype.3MF");
    for (const auto& c : ft.at(0).vertexColors)
        EXPECT_EQ(c.a, 0.0f);
}

TEST_F(ThreeMfReader, PerFaceColoursStayConstantOverTheFace) {
    const auto parts = readMesh(kData + "/3mf-samples/rhombicuboctahedron_color.3mf");
    const MeshPart& p = parts.at(0);
    std::set<std::array<float, 4>> distinct;
    for (size_t f = 0; f < p.triangles.size(); ++f) {
        EXPECT_EQ(cornerColor(p, f, 0), cornerColor(p, f, 1));
        EXPECT_EQ(cornerColor(p, f, 0), cornerColor(p, f, 2));
        const glm::vec4 c = cornerColor(p, f, 0);
        distinct.insert({c.r, c.g, c.b, c.a});
    }
    EXPECT_EQ(distinct.size(), 5u); // the colorgroup's five colours
}

TEST_F(ThreeMfReader, BuildItemTransformsAndUnits) {
    // multiple_cylinders: one mesh placed by six items 21 mm apart along x.
    const auto parts = readMesh(kData + "/3mf-samples/multiple_cylinders.3mf");
    ASSERT_EQ(parts.size(), 6u);
    std::set<std::string> names;
    for (size_t i = 0; i < parts.size(); ++i) {
        double lo = 1e9;
        for (const auto& v : parts[i].positions)
            lo = std::min(lo, v.x);
        names.insert(parts[i].name);
        if (i < 3) {
            EXPECT_NEAR(lo, 21.0 * double(i), 1e-9) << parts[i].name;
        }
    }
    EXPECT_EQ(names.size(), 6u) << "repeated object names are made unique";
    EXPECT_EQ(parts[1].name, "Cylinder #2");
    // multiprop-opaque is in centimetres: its 10-unit cube is 100 mm.
    const auto cm = readMesh(kData + "/3mf-samples/multiprop-opaque.3mf");
    double hi = 0;
    for (const auto& v : cm.at(0).positions)
        hi = std::max(hi, v.x);
    EXPECT_DOUBLE_EQ(hi, 100.0);
}

TEST_F(ThreeMfReader, TexturesAreExtractedAndMapped) {
    const auto parts = readMesh(kData + "/lib3mf/3mfbase9_ladybug.3mf");
    const MeshPart& p = parts.at(0);
    ASSERT_EQ(p.textures.size(), 1u);
    EXPECT_FALSE(p.textures[0].flipV) << "3MF's v = 0 is the bottom row";
    auto in = OIIO::ImageInput::open(p.textures[0].path);
    ASSERT_TRUE(in) << p.textures[0].path;
    EXPECT_EQ(in->spec().width, 939);
    EXPECT_EQ(in->spec().height, 420);
    EXPECT_EQ(texturedTriangles(p), 1860u);
    ASSERT_EQ(p.cornerTexcoords.size(), 3 * p.triangles.size());
    for (const auto& uv : p.cornerTexcoords) {
        EXPECT_GE(uv.x, 0.0f);
        EXPECT_LE(uv.x, 1.0f);
    }
    // The escaped part names ("tex 5 &amp; more &apos;.png") resolve to the archive's entries.
    const auto esc = readMesh(kData + "/lib3mf/texturecube_with_EscapeCharacters.3mf");
    EXPECT_EQ(esc.at(0).textures.size(), 6u);
}

TEST_F(ThreeMfReader, MultipropertiesMultiplyColourAndTexture) {
    // multiprop-opaque: pids "1 4 5" = colorgroup #0090FF, texture Star.png, texture Smiley.png,
    // blended by "mix" (the default); the two textured triangles take the colour and the first
    // texture (Star.png), and print opaque: a mix over an opaque colour is opaque.
    const auto parts = readMesh(kData + "/3mf-samples/multiprop-opaque.3mf");
    const MeshPart& p = parts.at(0);
    EXPECT_EQ(texturedTriangles(p), 2u);
    for (size_t f = 0; f < p.triangles.size(); ++f) {
        if (p.faceMaterial[f] < 0 || p.materials[size_t(p.faceMaterial[f])].texture < 0) continue;
        const glm::vec4 c = cornerColor(p, f, 0);
        EXPECT_NEAR(c.r, 0.0f, 1e-6);
        EXPECT_NEAR(c.g, 144.0f / 255.0f, 1e-6);
        EXPECT_NEAR(c.b, 1.0f, 1e-6);
        EXPECT_EQ(c.a, 1.0f);
        const Material& m = p.materials[size_t(p.faceMaterial[f])];
        EXPECT_EQ(m.name, "/3D/Texture/Star.png");
        EXPECT_EQ(m.alphaMode, Material::AlphaMode::Opaque);
    }
}

TEST_F(ThreeMfReader, MultipropertiesMixColoursInLinearLight) {
    // Two layers: a 50 % translucent blue base material, then opaque red by "mix" (the
    // default) or by "multiply".
    const std::string res =
        "<m:colorgroup id=\"5\"><m:color color=\"#FF0000FF\"/></m:colorgroup>"
        "<basematerials id=\"6\"><base name=\"b\" displaycolor=\"#0000FF80\"/></basematerials>"
        "<m:multiproperties id=\"7\" pids=\"6 5\"><m:multi pindices=\"0 0\"/>"
        "</m:multiproperties><m:multiproperties id=\"8\" pids=\"6 5\" "
        "blendmethods=\"multiply\"><m:multi pindices=\"0 0 9\"/></m:multiproperties>";
    const auto mix = readMesh(makePackage("mix.3mf", tetra("", "", res, "pid=\"7\" pindex=\"0\"")));
    // mix: rgb = red·1 + blue·0 (red's A is 1), a = 1 + a_blue·0 = 1.
    const glm::vec4 c = mix.at(0).vertexColors.at(0);
    EXPECT_NEAR(c.r, 1.0f, 1e-6);
    EXPECT_NEAR(c.b, 0.0f, 1e-6);
    EXPECT_NEAR(c.a, 1.0f, 1e-6);
    const auto mul = readMesh(makePackage("mul.3mf", tetra("", "", res, "pid=\"8\" pindex=\"0\"")));
    // multiply: blue × red = black, A = 128/255 × 1; the extra pindex is ignored.
    const glm::vec4 d = mul.at(0).vertexColors.at(0);
    EXPECT_NEAR(d.r + d.g + d.b, 0.0f, 1e-6);
    EXPECT_NEAR(d.a, 128.0f / 255.0f, 1e-6);
}

TEST_F(ThreeMfReader, MergePartsGivesOnePart) {
    MeshReadOptions o;
    o.splitParts = false;
    const auto parts = readMesh(kData + "/3mf-samples/multiple_cylinders.3mf", o);
    ASSERT_EQ(parts.size(), 1u);
    EXPECT_EQ(parts[0].triangles.size(), 528u);
    EXPECT_EQ(parts[0].name, "multiple_cylinders");
}

TEST_F(ThreeMfReader, LegacyColoursAndTextures) {
    const auto mat = readMesh(kData + "/lib3mf/Material_093.3mf");
    std::set<std::array<float, 4>> colours;
    for (const auto& c : mat.at(0).vertexColors)
        colours.insert({c.r, c.g, c.b, c.a});
    // <color> #FFFFFF, #FD080E, #8A74FF: white and the two others are used.
    EXPECT_TRUE(colours.count({253.0f / 255.0f, 8.0f / 255.0f, 14.0f / 255.0f, 1.0f}));
    const auto tex = readMesh(kData + "/lib3mf/Texture_093.3mf");
    EXPECT_EQ(texturedTriangles(tex.at(0)), 745u); // the triangles with colorid tex(…)
}

// ---- Broken files ----

TEST_F(ThreeMfReader, ConformanceMustFailFilesAreRefused) {
    const std::pair<const char*, const char*> cases[] = {
        {"3mf-samples/MUSTFAIL_3MF100_Extension_Chapter2_DuplicatedColorGroupId.3mf", "used twice"},
        {"3mf-samples/MUSTFAIL_3MF100_Extension_Chapter2_MissingColorValue.3mf", "no color"},
        {"3mf-samples/MUSTFAIL_3MF100_Extension_Chapter3_DuplicatedTexture2DGroup.3mf",
         "used twice"},
        {"3mf-samples/MUSTFAIL_3MF100_Extension_Chapter5c_MultipleReferenceToColorgroup.3mf",
         "more than one colorgroup"},
        {"3mf-samples/MUSTFAIL_3MF100_Extension_Chapter6_2DTexture_InvalidContentType.3mf",
         "content type"},
        {"3mf-samples/MUSTFAIL_3MF100_Extension_Chapter6_2DTexture_MissingPath.3mf", "no path"},
        {"3mf-samples/MUSTFAIL_Chapter2.1.1a_PartsRelationships_NonExist3DModelPart.3mf",
         "relationship"},
        {"3mf-samples/MUSTFAIL_Chapter2.3.2a_NonUTF_Encoding.3mf", "XML"},
        {"3mf-samples/MUSTFAIL_Chapter3.4.3.1a_NotMatchingObjectIdInBuildItem.3mf",
         "names object 14"},
        {"3mf-samples/MUSTFAIL_Chapter3.4c_MissingResourceElement.3mf", "no <resources>"},
        {"3mf-samples/MUSTFAIL_Chapter4b_PID_IsNotSpecified.3mf", "pindex but no pid"},
        {"assimp/malformed_property_index_oob.3mf", "out of range"},
        {"lib3mf/GEN-M-ADA-ITEM-TRANSFORM-0.3mf", "duplicate attribute"},
        {"lib3mf/MultiProperty_Out_incorrect.3mf", "blendmethods"},
        {"lib3mf/N_XXX_0422_01.3mf", "'0,500' is not a number"},
    };
    for (const auto& [file, why] : cases) {
        SCOPED_TRACE(file);
        expectInputError(kData + "/malformed/" + file, {why});
    }
}

TEST_F(ThreeMfReader, TruncatedAndNonZipFilesAreRefused) {
    std::ifstream in(kData + "/lib3mf/Texture.3mf", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    for (const size_t keep : {bytes.size() / 2, bytes.size() - 30, size_t(100)}) {
        const std::string path = (mDir / ("cut" + std::to_string(keep) + ".3mf")).string();
        std::ofstream(path, std::ios::binary).write(bytes.data(), std::streamsize(keep));
        expectInputError(path, {"zip"});
    }
    const std::string text = (mDir / "text.3mf").string();
    std::ofstream(text) << "solid not a zip\n";
    expectInputError(text, {"not a readable zip archive"});
}

TEST_F(ThreeMfReader, ZipBombIsRefusedByRatio) {
    // 20 MiB of spaces inside a valid model deflate to about 20 KiB: a ratio near 1000.
    std::string model = tetra();
    model.insert(model.find("<resources>"), size_t(20) << 20, ' ');
    const std::string path = makePackage("bomb.3mf", model);
    ASSERT_LT(fs::file_size(path), size_t(1) << 20);
    expectInputError(path, {"3dmodel.model", "zip bomb"});
}

TEST_F(ThreeMfReader, ExternalEntitiesAndEntityExpansionAreRefused) {
    const std::string xxe = makePackage(
        "xxe.3mf", tetra("<!DOCTYPE model [<!ENTITY e SYSTEM \"file:///etc/passwd\">]>", "",
                         "<m:colorgroup id=\"5\"><m:color color=\"&e;\"/></m:colorgroup>"));
    expectInputError(xxe, {"DOCTYPE"});
    std::string laughs = "<!DOCTYPE model [<!ENTITY a \"lol\">";
    for (char c = 'b'; c <= 'j'; ++c)
        laughs += std::string("<!ENTITY ") + c + " \"&" + char(c - 1) + ";&" + char(c - 1) + ";&" +
                  char(c - 1) + ";&" + char(c - 1) + ";&" + char(c - 1) + ";\">";
    laughs += "]>";
    const std::string bomb = makePackage(
        "laughs.3mf",
        tetra(laughs, "", "<m:colorgroup id=\"5\"><m:color color=\"&j;\"/></m:colorgroup>"));
    expectInputError(bomb, {"DOCTYPE"});
}

TEST_F(ThreeMfReader, UnknownRequiredExtensionIsRefused) {
    const std::string path = makePackage(
        "req.3mf",
        tetra("", "xmlns:b=\"http://schemas.microsoft.com/3dmanufacturing/beamlattice/2017/02\" "
                  "requiredextensions=\"b\""));
    expectInputError(path, {"requires the 3MF extension", "beamlattice"});
    // The Materials extension itself is known.
    const std::string ok = makePackage("reqm.3mf", tetra("", "requiredextensions=\"m\""));
    EXPECT_EQ(readMesh(ok).at(0).triangles.size(), 4u);
}

TEST_F(ThreeMfReader, NanCoordinatesAndBadIndicesAreRefused) {
    expectInputError(makePackage("nan.3mf", tetra("", "", "", "", "nan")), {"NaN"});
    expectInputError(makePackage("inf.3mf", tetra("", "", "", "", "1e999")), {"1e999"});
    std::string oob = tetra();
    oob.replace(oob.find("v3=\"1\""), 6, "v3=\"9\"");
    expectInputError(makePackage("oob.3mf", oob), {"refers to vertex 9", "4 vertices"});
    expectInputError(
        makePackage("pid.3mf",
                    tetra("", "",
                          "<m:colorgroup id=\"5\"><m:color color=\"#FF0000\"/></m:colorgroup>", "",
                          "0", "pid=\"5\" p1=\"3\"")),
        {"property index 3", "out of range"});
    expectInputError(
        makePackage("cycle.3mf", "<?xml version=\"1.0\"?><model xmlns=\"" + std::string(kCore) +
                                     "\"><resources><object id=\"1\"><components><component "
                                     "objectid=\"2\"/></components></object><object id=\"2\">"
                                     "<components><component objectid=\"1\"/></components>"
                                     "</object></resources><build><item objectid=\"1\"/></build>"
                                     "</model>"),
        {"cycle"});
}

TEST_F(ThreeMfReader, ComponentExpansionIsBounded) {
    // Object k + 1 holds object k twice: 2^30 instances of the tetrahedron at the top.
    std::string model = tetra();
    std::string objects;
    for (int k = 1; k <= 30; ++k)
        objects += "<object id=\"" + std::to_string(k + 1) +
                   "\" type=\"model\"><components>"
                   "<component objectid=\"" +
                   std::to_string(k) + "\"/><component objectid=\"" + std::to_string(k) +
                   "\"/></components></object>";
    model.insert(model.find("</resources>"), objects);
    const std::string item = "<item objectid=\"1\"/>";
    model.replace(model.find(item), item.size(), "<item objectid=\"31\"/>");
    expectInputError(makePackage("fanout.3mf", model), {"object instances"});
}

TEST_F(ThreeMfReader, MissingTextureIsAnErrorUnlessAColourIsGiven) {
    const std::string res = "<m:texture2d id=\"5\" path=\"/3D/Texture/gone.png\" "
                            "contenttype=\"image/png\"/><m:texture2dgroup id=\"6\" texid=\"5\">"
                            "<m:tex2coord u=\"0\" v=\"0\"/></m:texture2dgroup>";
    const std::string path = makePackage("gone.3mf", tetra("", "", res, "pid=\"6\" pindex=\"0\""));
    expectInputError(path, {"/3D/Texture/gone.png", "not in the archive"});
    MeshReadOptions o;
    o.missingTextureColor = glm::vec4(1.0f, 0.0f, 1.0f, 1.0f);
    const auto parts = readMesh(path, o);
    const MeshPart& p = parts.at(0);
    ASSERT_EQ(p.materials.size(), 1u);
    EXPECT_EQ(p.materials[0].texture, -1);
    EXPECT_EQ(p.materials[0].baseColor, glm::vec4(1.0f, 0.0f, 1.0f, 1.0f));
}

} // namespace
