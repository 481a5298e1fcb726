// Tests of the "gltf" mesh reader (plugins/readers/gltf/): real files from the glTF Asset
// Generator and Sample Assets (tests/data/gltf, with their licences), glTF files generated here
// (JSON with a base64 data: buffer, or GLB), broken files, and every glTF in the shared set.
#include <metamer/core/Error.h>
#include <metamer/io/MeshReader.h>

#include <OpenImageIO/imageio.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const std::string kData = std::string(METAMER_TEST_DATA) + "/gltf";
const std::string kShared = std::string(METAMER_SOURCE_DIR) + "/../shared/data/meshes";

constexpr int kFloat = 5126, kUByte = 5121, kUShort = 5123, kUInt = 5125;

// The sRGB decoding curve (IEC 61966-2-1), the inverse of what the reader applies: a round trip
// through it checks the reader's linear → sRGB conversion.
double srgbToLinear(double s) {
    return s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4);
}

std::string base64(const std::vector<unsigned char>& in) {
    static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    for (size_t i = 0; i < in.size(); i += 3) {
        const uint32_t n = (uint32_t(in[i]) << 16) | (i + 1 < in.size() ? in[i + 1] << 8 : 0) |
                           (i + 2 < in.size() ? in[i + 2] : 0);
        out += table[(n >> 18) & 63];
        out += table[(n >> 12) & 63];
        out += i + 1 < in.size() ? table[(n >> 6) & 63] : '=';
        out += i + 2 < in.size() ? table[n & 63] : '=';
    }
    return out;
}

std::vector<unsigned char> readBytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::vector<unsigned char>((std::istreambuf_iterator<char>(in)),
                                      std::istreambuf_iterator<char>());
}

void writeBytes(const std::string& path, const std::vector<unsigned char>& bytes) {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

void writeText(const std::string& path, const std::string& text) {
    std::ofstream(path, std::ios::binary) << text;
}

/// Builds a glTF document around one binary buffer.
class GltfBuilder {
public:
    GltfBuilder() {
        doc["asset"] = {{"version", "2.0"}};
        doc["bufferViews"] = json::array();
        doc["accessors"] = json::array();
    }

    template <typename T> int view(const std::vector<T>& values, size_t stride = 0) {
        while (bin.size() % 4)
            bin.push_back(0);
        const size_t offset = bin.size();
        const auto* p = reinterpret_cast<const unsigned char*>(values.data());
        bin.insert(bin.end(), p, p + values.size() * sizeof(T));
        json v = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", values.size() * sizeof(T)}};
        if (stride) v["byteStride"] = stride;
        doc["bufferViews"].push_back(v);
        return int(doc["bufferViews"].size()) - 1;
    }

    int accessor(int view, int componentType, size_t count, const std::string& type,
                 size_t byteOffset = 0, bool normalized = false) {
        json a = {{"componentType", componentType}, {"count", count}, {"type", type}};
        if (view >= 0) a["bufferView"] = view;
        if (byteOffset) a["byteOffset"] = byteOffset;
        if (normalized) a["normalized"] = true;
        doc["accessors"].push_back(a);
        return int(doc["accessors"].size()) - 1;
    }

    int floats(const std::vector<float>& v, const std::string& type) {
        const int n = type == "VEC2" ? 2 : type == "VEC3" ? 3 : type == "VEC4" ? 4 : 1;
        return accessor(view(v), kFloat, v.size() / size_t(n), type);
    }

    int indices(const std::vector<uint32_t>& v) {
        return accessor(view(v), kUInt, v.size(), "SCALAR");
    }

    /// A .gltf with the buffer as a data: URI.
    std::string writeGltf(const std::string& path) {
        json d = doc;
        d["buffers"] = {{{"byteLength", bin.size()},
                         {"uri", "data:application/octet-stream;base64," + base64(bin)}}};
        writeText(path, d.dump());
        return path;
    }

    /// A .glb with the buffer in the BIN chunk.
    std::string writeGlb(const std::string& path) {
        json d = doc;
        d["buffers"] = {{{"byteLength", bin.size()}}};
        std::string text = d.dump();
        while (text.size() % 4)
            text += ' ';
        std::vector<unsigned char> b = bin;
        while (b.size() % 4)
            b.push_back(0);
        std::vector<unsigned char> out;
        auto u32 = [&](uint32_t v) {
            for (int k = 0; k < 4; ++k)
                out.push_back((v >> (8 * k)) & 255);
        };
        out.insert(out.end(), {'g', 'l', 'T', 'F'});
        u32(2);
        u32(uint32_t(12 + 8 + text.size() + 8 + b.size()));
        u32(uint32_t(text.size()));
        u32(0x4E4F534Au);
        out.insert(out.end(), text.begin(), text.end());
        u32(uint32_t(b.size()));
        u32(0x004E4942u);
        out.insert(out.end(), b.begin(), b.end());
        writeBytes(path, out);
        return path;
    }

    json doc;
    std::vector<unsigned char> bin;
};

/// The unit tetrahedron, wound counter-clockwise seen from outside: signed volume 1/6.
const std::vector<float> kTetPositions = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
const std::vector<uint32_t> kTetIndices = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};

/// Σ p0·(p1×p2)/6: positive for a closed mesh wound counter-clockwise outward.
double signedVolume(const metamer::MeshPart& part) {
    double v = 0.0;
    for (const auto& t : part.triangles)
        v +=
            glm::dot(part.positions[t[0]], glm::cross(part.positions[t[1]], part.positions[t[2]])) /
            6.0;
    return v;
}

glm::dvec3 faceNormal(const metamer::MeshPart& part, size_t f) {
    const auto& t = part.triangles[f];
    return glm::normalize(glm::cross(part.positions[t[1]] - part.positions[t[0]],
                                     part.positions[t[2]] - part.positions[t[0]]));
}

class GltfReader : public ::testing::Test {
protected:
    void SetUp() override {
        mDir = fs::temp_directory_path() /
               ("metamer-test-gltf-" + std::to_string(::getpid()) + "-" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(mDir);
        fs::create_directories(mDir);
    }
    void TearDown() override { fs::remove_all(mDir); }
    std::string path(const std::string& name) const { return (mDir / name).string(); }

    /// The message of the InputError that reading path throws ("" if none is thrown).
    static std::string errorOf(const std::string& path) {
        try {
            metamer::readMesh(path);
        } catch (const metamer::InputError& e) {
            return e.what();
        }
        return "";
    }

    fs::path mDir;
};

std::string vertexColorFile(const char* n) {
    return kData + "/AssetGenerator/Mesh_PrimitiveVertexColor/Mesh_PrimitiveVertexColor_" + n +
           ".gltf";
}
std::string alphaBlendFile(const char* n) {
    return kData + "/AssetGenerator/Material_AlphaBlend/Material_AlphaBlend_" + n + ".gltf";
}

} // namespace

TEST_F(GltfReader, RegistersForGltfAndGlb) {
    const auto reader = metamer::MeshReaderRegistry::instance().create("mesh reader", "gltf");
    const auto exts = reader->extensions();
    EXPECT_EQ(std::set<std::string>(exts.begin(), exts.end()),
              (std::set<std::string>{"gltf", "glb"}));
}

// COLOR_0 as float (03), normalised ubyte (04) and normalised ushort (05) is the same colour.
// The files have no material: glTF's default material is OPAQUE, so the part gets a default
// Material with AlphaMode::Opaque and COLOR_0's A (0.2 in these files) is stored as given.
TEST_F(GltfReader, VertexColorEncodingsAgree) {
    const auto f = metamer::readMesh(vertexColorFile("03"));
    const auto b = metamer::readMesh(vertexColorFile("04"));
    const auto s = metamer::readMesh(vertexColorFile("05"));
    ASSERT_EQ(f.size(), 1u);
    ASSERT_EQ(b.size(), 1u);
    ASSERT_EQ(s.size(), 1u);
    ASSERT_EQ(f[0].positions.size(), 4u);
    EXPECT_EQ(f[0].triangles.size(), 2u);
    ASSERT_EQ(f[0].vertexColors.size(), 4u);
    ASSERT_EQ(b[0].vertexColors.size(), 4u);
    ASSERT_EQ(s[0].vertexColors.size(), 4u);
    for (size_t i = 0; i < 4; ++i)
        for (int c = 0; c < 4; ++c) {
            EXPECT_NEAR(b[0].vertexColors[i][c], f[0].vertexColors[i][c], 1.0 / 255.0);
            EXPECT_NEAR(s[0].vertexColors[i][c], f[0].vertexColors[i][c], 1.0 / 255.0);
        }
    // The file's colours are green, red, yellow, blue (linear 0/1, unchanged by the sRGB curve).
    const glm::vec3 expected[4] = {{0, 1, 0}, {1, 0, 0}, {1, 1, 0}, {0, 0, 1}};
    for (size_t i = 0; i < 4; ++i) {
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(f[0].vertexColors[i][c], expected[i][c], 1e-6);
        EXPECT_NEAR(f[0].vertexColors[i].a, 0.2f, 1e-6) << "A is not rewritten by the reader";
    }
    ASSERT_EQ(f[0].materials.size(), 1u);
    EXPECT_EQ(f[0].materials[0].baseColor, glm::vec4(1.0f));
    EXPECT_EQ(f[0].materials[0].texture, -1);
    EXPECT_EQ(f[0].materials[0].alphaMode, metamer::Material::AlphaMode::Opaque)
        << "glTF's default material is OPAQUE";
    EXPECT_EQ(f[0].faceMaterial, (std::vector<int32_t>{0, 0}));
}

// BLEND keeps COLOR_0's alpha; its RGB (linear 0.3) is converted to sRGB.
TEST_F(GltfReader, BlendKeepsVertexAlphaAndConvertsLinearRgb) {
    const auto parts = metamer::readMesh(alphaBlendFile("00"));
    ASSERT_EQ(parts.size(), 1u);
    const auto& p = parts[0];
    ASSERT_EQ(p.vertexColors.size(), 4u);
    std::multiset<int> alphas;
    for (const auto& c : p.vertexColors) {
        alphas.insert(int(std::lround(c.a * 10)));
        EXPECT_NEAR(c.a * 10, std::round(c.a * 10), 1e-5);
        for (int k = 0; k < 3; ++k)
            EXPECT_NEAR(srgbToLinear(c[k]), 0.3, 1e-5);
    }
    EXPECT_EQ(alphas, (std::multiset<int>{2, 4, 6, 8}));
    ASSERT_EQ(p.materials.size(), 1u);
    EXPECT_EQ(p.materials[0].baseColor, glm::vec4(1.0f));
    EXPECT_EQ(p.materials[0].alphaMode, metamer::Material::AlphaMode::Keep);
}

TEST_F(GltfReader, BlendKeepsFactorAlpha) {
    const auto parts = metamer::readMesh(alphaBlendFile("02"));
    ASSERT_EQ(parts.size(), 1u);
    ASSERT_EQ(parts[0].materials.size(), 1u);
    EXPECT_NEAR(parts[0].materials[0].baseColor.a, 0.7f, 1e-6);
    EXPECT_EQ(glm::vec3(parts[0].materials[0].baseColor), glm::vec3(1.0f));
    EXPECT_EQ(parts[0].materials[0].alphaMode, metamer::Material::AlphaMode::Keep);
    EXPECT_TRUE(parts[0].vertexColors.empty());
    EXPECT_TRUE(parts[0].cornerTexcoords.empty());
}

TEST_F(GltfReader, ExternalTextureResolvesBesideTheFile) {
    const auto parts = metamer::readMesh(alphaBlendFile("01"));
    ASSERT_EQ(parts.size(), 1u);
    const auto& p = parts[0];
    ASSERT_EQ(p.textures.size(), 1u);
    ASSERT_EQ(p.materials.size(), 1u);
    EXPECT_EQ(p.materials[0].texture, 0);
    EXPECT_TRUE(fs::exists(p.textures[0].path)) << p.textures[0].path;
    EXPECT_TRUE(
        fs::equivalent(p.textures[0].path,
                       kData + "/AssetGenerator/Material_AlphaBlend/Textures/BaseColor_Plane.png"));
    EXPECT_TRUE(p.textures[0].flipV);
    EXPECT_EQ(p.textures[0].wrapS, metamer::TextureWrap::Repeat);
    EXPECT_EQ(p.textures[0].wrapT, metamer::TextureWrap::Repeat);
    EXPECT_EQ(p.cornerTexcoords.size(), 6u);
    for (const auto& uv : p.cornerTexcoords) {
        EXPECT_GE(uv.x, 0.0f);
        EXPECT_LE(uv.x, 1.0f);
    }
}

// 06 = vertex alpha × factor alpha × texture: all three survive.
TEST_F(GltfReader, BlendCombinesAllThreeSources) {
    const auto parts = metamer::readMesh(alphaBlendFile("06"));
    ASSERT_EQ(parts.size(), 1u);
    const auto& p = parts[0];
    EXPECT_NEAR(p.materials.at(0).baseColor.a, 0.7f, 1e-6);
    EXPECT_EQ(p.materials.at(0).texture, 0);
    ASSERT_EQ(p.vertexColors.size(), 4u);
    EXPECT_LT(p.vertexColors[0].a, 1.0f);
    EXPECT_EQ(p.cornerTexcoords.size(), 6u);
}

// A real GLB with VEC3 float colours equal to the positions of a unit cube, and no material.
TEST_F(GltfReader, BoxVertexColorsGlb) {
    const auto parts = metamer::readMesh(kData + "/BoxVertexColors/BoxVertexColors.glb");
    ASSERT_EQ(parts.size(), 1u);
    const auto& p = parts[0];
    EXPECT_EQ(p.triangles.size(), 12u);
    ASSERT_EQ(p.vertexColors.size(), p.positions.size());
    for (size_t i = 0; i < p.positions.size(); ++i) {
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(srgbToLinear(p.vertexColors[i][c]), p.positions[i][c], 1e-5);
        EXPECT_EQ(p.vertexColors[i].a, 1.0f) << "VEC3 colours have A = 1";
    }
    ASSERT_EQ(p.materials.size(), 1u);
    EXPECT_EQ(p.materials[0].baseColor, glm::vec4(1.0f));
    EXPECT_EQ(p.materials[0].alphaMode, metamer::Material::AlphaMode::Opaque);
    EXPECT_NEAR(signedVolume(p), 1.0, 1e-9) << "closed unit cube, wound outward";
}

// A parent with translation + rotation + scale over a child with a translation, a mirrored node
// (negative determinant), and one mesh instanced three times.
TEST_F(GltfReader, NodeTransformsInstancingAndMirroring) {
    GltfBuilder g;
    const int pos = g.floats(kTetPositions, "VEC3");
    const int idx = g.indices(kTetIndices);
    g.doc["meshes"] = {{{"name", "tet"},
                        {"primitives", {{{"attributes", {{"POSITION", pos}}}, {"indices", idx}}}}}};
    const double s = std::sqrt(0.5);
    const std::vector<double> mirror = {-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -3, 1};
    g.doc["nodes"] = {{{"name", "parent"},
                       {"mesh", 0},
                       {"children", {1}},
                       {"translation", {10, 0, 0}},
                       {"rotation", {0, 0, s, s}},
                       {"scale", {2, 2, 2}}},
                      {{"name", "child"}, {"mesh", 0}, {"translation", {0, 0, 5}}},
                      {{"name", "mirror"}, {"mesh", 0}, {"matrix", mirror}}};
    g.doc["scenes"] = {{{"nodes", {0, 2}}}};
    g.doc["scene"] = 0;
    const std::string file = g.writeGltf(path("nodes.gltf"));

    // The oracle composes the same transforms another way: angle-axis rotation, glm helpers.
    const glm::dmat4 parent =
        glm::scale(glm::rotate(glm::translate(glm::dmat4(1.0), glm::dvec3(10, 0, 0)), M_PI / 2,
                               glm::dvec3(0, 0, 1)),
                   glm::dvec3(2.0));
    const glm::dmat4 child = parent * glm::translate(glm::dmat4(1.0), glm::dvec3(0, 0, 5));
    const glm::dmat4 mirrored = glm::make_mat4(mirror.data());
    const std::map<std::string, std::pair<glm::dmat4, double>> expected = {
        {"parent", {parent, 8.0 / 6.0}},
        {"child", {child, 8.0 / 6.0}},
        {"mirror", {mirrored, 1.0 / 6.0}}};

    const auto parts = metamer::readMesh(file);
    ASSERT_EQ(parts.size(), 3u);
    for (const auto& part : parts) {
        SCOPED_TRACE(part.name);
        ASSERT_TRUE(expected.count(part.name));
        const auto& [m, volume] = expected.at(part.name);
        ASSERT_EQ(part.positions.size(), 4u);
        ASSERT_EQ(part.triangles.size(), 4u);
        for (size_t i = 0; i < 4; ++i) {
            const glm::dvec3 p0(kTetPositions[3 * i], kTetPositions[3 * i + 1],
                                kTetPositions[3 * i + 2]);
            const glm::dvec3 want(m * glm::dvec4(p0, 1.0));
            for (int c = 0; c < 3; ++c)
                EXPECT_NEAR(part.positions[i][c], want[c], 1e-9);
        }
        EXPECT_NEAR(signedVolume(part), volume, 1e-9) << "triangles must stay outward-wound";
    }
    // The child's first vertex worked by hand: (0,0,0) + (0,0,5), ×2, rotated 90° about z, +10x.
    EXPECT_NEAR(parts[1].positions[0].x, 10.0, 1e-9);
    EXPECT_NEAR(parts[1].positions[0].z, 10.0, 1e-9);

    metamer::MeshReadOptions whole;
    whole.splitParts = false;
    const auto one = metamer::readMesh(file, whole);
    ASSERT_EQ(one.size(), 1u);
    EXPECT_EQ(one[0].name, "nodes");
    EXPECT_EQ(one[0].triangles.size(), 12u);
    EXPECT_NEAR(signedVolume(one[0]), 17.0 / 6.0, 1e-9);
}

TEST_F(GltfReader, StripsFansStridesSparseAndSkippedLines) {
    GltfBuilder g;
    // A unit quad in z = 0 as a non-indexed strip (0,1,2),(2,1,3), facing +z.
    const int stripPos = g.floats({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0}, "VEC3");
    // A pentagon fan with unsigned byte indices and an interleaved position + colour buffer.
    std::vector<float> interleaved;
    for (int k = 0; k < 5; ++k) {
        const double a = 2 * M_PI * k / 5;
        interleaved.insert(interleaved.end(),
                           {float(std::cos(a)), float(std::sin(a)), 2.0f, 1.0f, 0.5f, 0.0f, 1.0f});
    }
    const int view = g.view(interleaved, /*stride=*/28);
    const int fanPos = g.accessor(view, kFloat, 5, "VEC3");
    const int fanColor = g.accessor(view, kFloat, 5, "VEC4", /*byteOffset=*/12);
    const int fanIdx = g.accessor(g.view(std::vector<uint8_t>{0, 1, 2, 3, 4}), kUByte, 5, "SCALAR");
    // A sparse POSITION: dense triangle (0,0,4),(1,0,4),(0,1,4), vertex 2 replaced by (0,2,4).
    const int densePos = g.floats({0, 0, 4, 1, 0, 4, 0, 1, 4}, "VEC3");
    const int sparseIdx = g.view(std::vector<uint16_t>{2, 0});
    const int sparseVal = g.view(std::vector<float>{0, 2, 4});
    g.doc["accessors"][densePos]["sparse"] = {
        {"count", 1},
        {"indices", {{"bufferView", sparseIdx}, {"componentType", kUShort}}},
        {"values", {{"bufferView", sparseVal}}}};
    // COLOR_0 VEC3 as normalised unsigned short.
    const int ushortColor =
        g.accessor(g.view(std::vector<uint16_t>{65535, 0, 0, 0, 65535, 0, 0, 0, 65535}), kUShort, 3,
                   "VEC3", 0, /*normalized=*/true);
    g.doc["meshes"] = {{{"primitives",
                         {{{"attributes", {{"POSITION", stripPos}}}, {"mode", 5}},
                          {{"attributes", {{"POSITION", fanPos}, {"COLOR_0", fanColor}}},
                           {"indices", fanIdx},
                           {"mode", 6}},
                          {{"attributes", {{"POSITION", densePos}, {"COLOR_0", ushortColor}}}},
                          {{"attributes", {{"POSITION", stripPos}}}, {"mode", 1}}}}}};
    g.doc["nodes"] = {{{"mesh", 0}}};
    const auto parts = metamer::readMesh(g.writeGlb(path("modes.glb")));
    ASSERT_EQ(parts.size(), 1u);
    const auto& p = parts[0];
    ASSERT_EQ(p.triangles.size(), 2u + 3u + 1u) << "the LINES primitive is skipped";
    EXPECT_EQ(p.positions.size(), 4u + 5u + 3u);
    for (size_t f = 0; f < p.triangles.size(); ++f)
        EXPECT_NEAR(faceNormal(p, f).z, 1.0, 1e-6) << "face " << f;
    // Strip: both triangles use all four corners between them.
    std::set<uint32_t> stripCorners;
    for (int f = 0; f < 2; ++f)
        for (int k = 0; k < 3; ++k)
            stripCorners.insert(p.triangles[size_t(f)][k]);
    EXPECT_EQ(stripCorners, (std::set<uint32_t>{0, 1, 2, 3}));
    // Fan: every triangle contains vertex 0 of the fan (part index 4).
    for (int f = 2; f < 5; ++f) {
        const auto& t = p.triangles[size_t(f)];
        EXPECT_TRUE(t[0] == 4 || t[1] == 4 || t[2] == 4);
    }
    // Sparse substitution.
    EXPECT_EQ(p.positions[9 + 2], glm::dvec3(0, 2, 4));
    EXPECT_EQ(p.positions[9 + 1], glm::dvec3(1, 0, 4));
    // Colours: strided VEC4 float (linear 0.5 → sRGB), ushort VEC3; the strip has none → white.
    ASSERT_EQ(p.vertexColors.size(), p.positions.size());
    EXPECT_EQ(p.vertexColors[0], glm::vec4(1.0f));
    EXPECT_NEAR(srgbToLinear(p.vertexColors[4].g), 0.5, 1e-5);
    EXPECT_EQ(p.vertexColors[4].a, 1.0f);
    for (int c = 0; c < 4; ++c) {
        EXPECT_NEAR(p.vertexColors[9][c], glm::vec4(1, 0, 0, 1)[c], 1e-6);
        EXPECT_NEAR(p.vertexColors[11][c], glm::vec4(0, 0, 1, 1)[c], 1e-6);
    }
}

// alphaMode and alphaCutoff go into the Material; the factor's A and COLOR_0's A are stored as
// the file gives them (the voxelizer applies the mode per point); baseColorFactor RGB is linear
// and becomes sRGB.
TEST_F(GltfReader, AlphaModesAndLinearFactor) {
    using Mode = metamer::Material::AlphaMode;
    GltfBuilder g;
    const int pos = g.floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
    const int col = g.floats({1, 1, 1, 0.4f, 1, 1, 1, 0.9f, 1, 1, 1, 0.5f}, "VEC4");
    g.doc["materials"] = {
        {{"name", "opaque"}, {"pbrMetallicRoughness", {{"baseColorFactor", {0.5, 0.2, 0.0, 0.3}}}}},
        {{"name", "maskLow"},
         {"alphaMode", "MASK"},
         {"pbrMetallicRoughness", {{"baseColorFactor", {1, 1, 1, 0.3}}}}},
        {{"name", "maskHigh"},
         {"alphaMode", "MASK"},
         {"alphaCutoff", 0.25},
         {"pbrMetallicRoughness", {{"baseColorFactor", {1, 1, 1, 0.3}}}}},
        {{"name", "maskVertex"}, {"alphaMode", "MASK"}},
        {{"name", "blend"},
         {"alphaMode", "BLEND"},
         {"pbrMetallicRoughness", {{"baseColorFactor", {1, 1, 1, 0.3}}}}}};
    json prims = json::array();
    for (int m = 0; m < 5; ++m)
        prims.push_back({{"attributes", {{"POSITION", pos}, {"COLOR_0", col}}}, {"material", m}});
    prims[1]["attributes"].erase("COLOR_0");
    prims[2]["attributes"].erase("COLOR_0");
    // A sixth primitive without a material: glTF's default material, OPAQUE.
    prims.push_back({{"attributes", {{"POSITION", pos}, {"COLOR_0", col}}}});
    g.doc["meshes"] = {{{"primitives", prims}}};
    g.doc["nodes"] = {{{"mesh", 0}}};
    const auto parts = metamer::readMesh(g.writeGltf(path("alpha.gltf")));
    ASSERT_EQ(parts.size(), 1u);
    const auto& p = parts[0];
    ASSERT_EQ(p.triangles.size(), 6u);
    ASSERT_EQ(p.vertexColors.size(), p.positions.size());
    auto materialOf = [&](size_t face) { return p.materials.at(size_t(p.faceMaterial.at(face))); };
    // COLOR_0's A on every face that has it, whatever the mode: (0.4, 0.9, 0.5) as given.
    for (const size_t face : {size_t(0), size_t(3), size_t(4), size_t(5)}) {
        const auto& t = p.triangles[face];
        EXPECT_NEAR(p.vertexColors[t[0]].a, 0.4f, 1e-6) << "face " << face;
        EXPECT_NEAR(p.vertexColors[t[1]].a, 0.9f, 1e-6) << "face " << face;
        EXPECT_NEAR(p.vertexColors[t[2]].a, 0.5f, 1e-6) << "face " << face;
    }
    const auto opaque = materialOf(0);
    EXPECT_EQ(opaque.name, "opaque");
    EXPECT_EQ(opaque.alphaMode, Mode::Opaque);
    EXPECT_NEAR(opaque.baseColor.a, 0.3f, 1e-6) << "the factor's A as given";
    EXPECT_NEAR(srgbToLinear(opaque.baseColor.r), 0.5, 1e-5);
    EXPECT_NEAR(srgbToLinear(opaque.baseColor.g), 0.2, 1e-5);
    EXPECT_EQ(opaque.baseColor.b, 0.0f);
    EXPECT_EQ(materialOf(1).alphaMode, Mode::Mask);
    EXPECT_EQ(materialOf(1).alphaCutoff, 0.5f) << "glTF's default cutoff";
    EXPECT_NEAR(materialOf(1).baseColor.a, 0.3f, 1e-6);
    EXPECT_EQ(materialOf(2).alphaMode, Mode::Mask);
    EXPECT_EQ(materialOf(2).alphaCutoff, 0.25f);
    EXPECT_NEAR(materialOf(2).baseColor.a, 0.3f, 1e-6) << "not thresholded by the reader";
    EXPECT_EQ(materialOf(3).alphaMode, Mode::Mask);
    EXPECT_EQ(materialOf(3).baseColor.a, 1.0f);
    EXPECT_EQ(materialOf(4).alphaMode, Mode::Keep);
    EXPECT_NEAR(materialOf(4).baseColor.a, 0.3f, 1e-6);
    EXPECT_EQ(materialOf(5).name, "default");
    EXPECT_EQ(materialOf(5).alphaMode, Mode::Opaque);
    EXPECT_EQ(materialOf(5).baseColor, glm::vec4(1.0f));
}

namespace {
/// A real 2×2 RGBA PNG written with OpenImageIO; returns its bytes.
std::vector<unsigned char> makePng(const std::string& file) {
    const unsigned char pixels[16] = {255, 0, 0, 255, 0, 255, 0, 128, 0, 0, 255, 255, 9, 9, 9, 0};
    auto out = OIIO::ImageOutput::create(file);
    if (!out) {
        ADD_FAILURE() << "OpenImageIO cannot write " << file;
        return {};
    }
    OIIO::ImageSpec spec(2, 2, 4, OIIO::TypeDesc::UINT8);
    EXPECT_TRUE(out->open(file, spec));
    EXPECT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, pixels));
    out->close();
    return readBytes(file);
}

/// A one-triangle textured mesh around `image` (a json "images" entry).
GltfBuilder texturedTriangle(const json& image, const json& sampler = json()) {
    GltfBuilder g;
    const int pos = g.floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
    const int uv0 = g.floats({0, 0, 1, 0, 0, 1}, "VEC2");
    const int uv1 = g.floats({0.5f, 0.5f, 0.25f, 0.5f, 0.5f, 0.75f}, "VEC2");
    g.doc["images"] = json::array({image});
    g.doc["textures"] = {{{"source", 0}}};
    if (!sampler.is_null()) {
        g.doc["samplers"] = json::array({sampler});
        g.doc["textures"][0]["sampler"] = 0;
    }
    g.doc["materials"] = {{{"alphaMode", "BLEND"},
                           {"pbrMetallicRoughness",
                            {{"baseColorTexture", {{"index", 0}, {"texCoord", 1}}},
                             {"baseColorFactor", {1, 1, 1, 0.5}}}}}};
    g.doc["meshes"] = {
        {{"primitives",
          {{{"attributes", {{"POSITION", pos}, {"TEXCOORD_0", uv0}, {"TEXCOORD_1", uv1}}},
            {"material", 0}}}}}};
    g.doc["nodes"] = {{{"mesh", 0}}};
    return g;
}
} // namespace

TEST_F(GltfReader, EmbeddedImageIsExtractedToARealFile) {
    const std::vector<unsigned char> png = makePng(path("source.png"));
    ASSERT_FALSE(png.empty());
    GltfBuilder g = texturedTriangle(json::object(), {{"wrapS", 33071}, {"wrapT", 33648}});
    const int view = g.view(png);
    g.doc["images"][0] = {{"bufferView", view}, {"mimeType", "image/png"}};
    const auto parts = metamer::readMesh(g.writeGlb(path("embedded.glb")));
    ASSERT_EQ(parts.size(), 1u);
    ASSERT_EQ(parts[0].textures.size(), 1u);
    const auto& tex = parts[0].textures[0];
    EXPECT_EQ(fs::path(tex.path).extension(), ".png");
    EXPECT_EQ(readBytes(tex.path), png) << tex.path;
    EXPECT_EQ(tex.wrapS, metamer::TextureWrap::ClampToEdge);
    EXPECT_EQ(tex.wrapT, metamer::TextureWrap::MirroredRepeat);
    EXPECT_TRUE(tex.flipV);
    // texCoord 1 selects TEXCOORD_1.
    ASSERT_EQ(parts[0].cornerTexcoords.size(), 3u);
    EXPECT_EQ(parts[0].cornerTexcoords[1], glm::vec2(0.25f, 0.5f));
    EXPECT_NEAR(parts[0].materials.at(0).baseColor.a, 0.5f, 1e-6);
    EXPECT_EQ(parts[0].materials.at(0).alphaMode, metamer::Material::AlphaMode::Keep);

    // The same image as a data: URI in a .gltf.
    GltfBuilder d = texturedTriangle({{"uri", "data:image/png;base64," + base64(png)}});
    const auto fromUri = metamer::readMesh(d.writeGltf(path("datauri.gltf")));
    ASSERT_EQ(fromUri[0].textures.size(), 1u);
    EXPECT_EQ(readBytes(fromUri[0].textures[0].path), png);
}

// A textured MASK material keeps its texture (whose alpha channel it thresholds per texel later)
// and its cutoff; an OPAQUE one keeps its texture too (its alpha is ignored per texel later).
TEST_F(GltfReader, TexturedMaskAndOpaqueKeepTextureAndMode) {
    const std::vector<unsigned char> png = makePng(path("rgba.png"));
    ASSERT_FALSE(png.empty());
    for (const char* mode : {"MASK", "OPAQUE"}) {
        SCOPED_TRACE(mode);
        GltfBuilder g = texturedTriangle({{"uri", "rgba.png"}});
        g.doc["materials"][0]["alphaMode"] = mode;
        g.doc["materials"][0]["alphaCutoff"] = 0.625;
        const auto parts = metamer::readMesh(g.writeGltf(path(std::string(mode) + ".gltf")));
        ASSERT_EQ(parts.size(), 1u);
        ASSERT_EQ(parts[0].materials.size(), 1u);
        const metamer::Material& m = parts[0].materials[0];
        EXPECT_EQ(m.texture, 0);
        ASSERT_EQ(parts[0].textures.size(), 1u);
        EXPECT_TRUE(fs::equivalent(parts[0].textures[0].path, path("rgba.png")));
        EXPECT_EQ(m.alphaMode, std::string(mode) == "MASK" ? metamer::Material::AlphaMode::Mask
                                                           : metamer::Material::AlphaMode::Opaque);
        EXPECT_EQ(m.alphaCutoff, 0.625f);
        EXPECT_NEAR(m.baseColor.a, 0.5f, 1e-6) << "the factor's A as given";
    }
}

TEST_F(GltfReader, PercentEncodedUriAndMissingTexture) {
    makePng(path("my tex.png"));
    GltfBuilder g = texturedTriangle({{"uri", "my%20tex.png"}});
    const auto parts = metamer::readMesh(g.writeGltf(path("encoded.gltf")));
    ASSERT_EQ(parts[0].textures.size(), 1u);
    EXPECT_TRUE(fs::equivalent(parts[0].textures[0].path, path("my tex.png")));

    GltfBuilder m = texturedTriangle({{"uri", "absent.png"}});
    const std::string file = m.writeGltf(path("missing.gltf"));
    const std::string message = errorOf(file);
    EXPECT_NE(message.find(file), std::string::npos) << message;
    EXPECT_NE(message.find("absent.png"), std::string::npos) << message;

    metamer::MeshReadOptions options;
    options.missingTextureColor = glm::vec4(0.5f, 0.25f, 1.0f, 0.8f);
    const auto dropped = metamer::readMesh(file, options);
    EXPECT_TRUE(dropped[0].textures.empty());
    EXPECT_EQ(dropped[0].materials.at(0).texture, -1);
    EXPECT_NEAR(dropped[0].materials[0].baseColor.g, 0.25f, 1e-6);
    EXPECT_NEAR(dropped[0].materials[0].baseColor.a, 0.5f * 0.8f, 1e-6);
}

TEST_F(GltfReader, TruncatedAndGarbageFilesAreInputErrors) {
    const std::vector<unsigned char> box =
        readBytes(kData + "/BoxVertexColors/BoxVertexColors.glb");
    ASSERT_GT(box.size(), 100u);
    for (const size_t keep : {size_t(8), size_t(40), box.size() / 2, box.size() - 4}) {
        const std::string file = path("truncated" + std::to_string(keep) + ".glb");
        writeBytes(file, std::vector<unsigned char>(box.begin(), box.begin() + long(keep)));
        const std::string message = errorOf(file);
        EXPECT_NE(message.find(file), std::string::npos) << keep << ": " << message;
        EXPECT_NE(message.find("truncated"), std::string::npos) << keep << ": " << message;
    }
    std::vector<unsigned char> garbage(4096);
    uint32_t state = 12345;
    for (auto& b : garbage)
        b = (state = state * 1664525u + 1013904223u) >> 24;
    for (const char* name : {"garbage.glb", "garbage.gltf"}) {
        writeBytes(path(name), garbage);
        const std::string message = errorOf(path(name));
        EXPECT_NE(message.find(path(name)), std::string::npos) << message;
    }
    // A GLB header over garbage chunks.
    std::vector<unsigned char> fakeGlb = box;
    std::copy(garbage.begin(), garbage.begin() + 200, fakeGlb.begin() + 20);
    writeBytes(path("fake.glb"), fakeGlb);
    EXPECT_NE(errorOf(path("fake.glb")).find(path("fake.glb")), std::string::npos);
    writeText(path("notjson.gltf"), "{\"asset\": {\"version\": \"2.0\"}, \"meshes\": [");
    EXPECT_NE(errorOf(path("notjson.gltf")).find("notjson.gltf"), std::string::npos);
}

TEST_F(GltfReader, MissingBinIsAnInputError) {
    const std::string file = path("Mesh_PrimitiveVertexColor_03.gltf");
    fs::copy_file(vertexColorFile("03"), file);
    const std::string message = errorOf(file);
    EXPECT_NE(message.find(file), std::string::npos) << message;
    EXPECT_NE(message.find("Mesh_PrimitiveVertexColor_03.bin"), std::string::npos) << message;
}

TEST_F(GltfReader, OutOfRangeDataIsAnInputError) {
    auto triangle = [](GltfBuilder& g, int pos, int idx) {
        json prim = {{"attributes", {{"POSITION", pos}}}};
        if (idx >= 0) prim["indices"] = idx;
        g.doc["meshes"] = {{{"primitives", {prim}}}};
        g.doc["nodes"] = {{{"mesh", 0}}};
    };
    struct Case {
        std::string name, expect;
        std::function<void(GltfBuilder&)> make;
    };
    const std::vector<Case> cases = {
        {"count.gltf", "do not fit",
         [&](GltfBuilder& g) {
             const int v = g.view(std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0});
             triangle(g, g.accessor(v, kFloat, 30, "VEC3"), -1);
         }},
        {"offset.gltf", "do not fit",
         [&](GltfBuilder& g) {
             const int v = g.view(std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0});
             triangle(g, g.accessor(v, kFloat, 3, "VEC3", /*byteOffset=*/8), -1);
         }},
        {"view.gltf", "bufferView 0 spans",
         [&](GltfBuilder& g) {
             const int v = g.view(std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0});
             g.doc["bufferViews"][v]["byteLength"] = 4000;
             triangle(g, g.accessor(v, kFloat, 3, "VEC3"), -1);
         }},
        {"index.gltf", "refers to vertex 7",
         [&](GltfBuilder& g) {
             triangle(g, g.floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3"), g.indices({0, 1, 7}));
         }},
        {"accessor.gltf", "accessor 9",
         [&](GltfBuilder& g) {
             g.floats({0, 0, 0}, "VEC3");
             triangle(g, 9, -1);
         }},
        {"nan.gltf", "NaN",
         [&](GltfBuilder& g) {
             triangle(g, g.floats({0, 0, 0, NAN, 0, 0, 0, 1, 0}, "VEC3"), -1);
         }},
        {"sparse.gltf", "sparse index 5",
         [&](GltfBuilder& g) {
             const int pos = g.floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
             g.doc["accessors"][pos]["sparse"] = {
                 {"count", 1},
                 {"indices",
                  {{"bufferView", g.view(std::vector<uint32_t>{5})}, {"componentType", kUInt}}},
                 {"values", {{"bufferView", g.view(std::vector<float>{0, 0, 0})}}}};
             triangle(g, pos, -1);
         }},
        {"cycle.gltf", "cycle",
         [&](GltfBuilder& g) {
             triangle(g, g.floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3"), -1);
             g.doc["nodes"] = {{{"mesh", 0}, {"children", {1}}}, {{"children", {0}}}};
             g.doc["scenes"] = {{{"nodes", {0}}}};
         }},
        {"lines.gltf", "no triangles",
         [&](GltfBuilder& g) {
             triangle(g, g.floats({0, 0, 0, 1, 0, 0}, "VEC3"), -1);
             g.doc["meshes"][0]["primitives"][0]["mode"] = 1;
         }},
    };
    for (const auto& c : cases) {
        GltfBuilder g;
        c.make(g);
        const std::string file = g.writeGltf(path(c.name));
        const std::string message = errorOf(file);
        EXPECT_NE(message.find(file), std::string::npos) << c.name << ": " << message;
        EXPECT_NE(message.find(c.expect), std::string::npos) << c.name << ": " << message;
    }
}

// Every glTF in the shared set loads with the instanced triangle count its README gives.
TEST_F(GltfReader, SharedMeshesLoadWithReadmeTriangleCounts) {
    if (!fs::is_directory(kShared)) GTEST_SKIP() << kShared << " is absent";
    const std::map<std::string, size_t> readme = {
        {"gltf-alpha/AlphaBlendModeTest/AlphaBlendModeTest.glb", 61},
        {"gltf-alpha/GlassBrokenWindow/GlassBrokenWindow.glb", 987},
        {"gltf-alpha/GlassVaseFlowers/GlassVaseFlowers.glb", 14036},
        {"gltf-alpha/GlassHurricaneCandleHolder/GlassHurricaneCandleHolder.glb", 4126},
        {"gltf-alpha/StainedGlassLamp/StainedGlassLamp.gltf", 35132},
        {"gltf-alpha/AssetGenerator/Material_AlphaBlend/Material_AlphaBlend_00.gltf", 2},
        {"gltf-alpha/AssetGenerator/Material_AlphaBlend/Material_AlphaBlend_01.gltf", 2},
        {"gltf-alpha/AssetGenerator/Material_AlphaBlend/Material_AlphaBlend_02.gltf", 2},
        {"gltf-alpha/AssetGenerator/Material_AlphaBlend/Material_AlphaBlend_06.gltf", 2},
        {"gltf-alpha/AssetGenerator/Mesh_PrimitiveVertexColor/Mesh_PrimitiveVertexColor_03.gltf",
         2},
        {"gltf-alpha/AssetGenerator/Mesh_PrimitiveVertexColor/Mesh_PrimitiveVertexColor_04.gltf",
         2},
        {"gltf-alpha/AssetGenerator/Mesh_PrimitiveVertexColor/Mesh_PrimitiveVertexColor_05.gltf",
         2},
        {"textured/Duck/Duck.glb", 4212},
        {"textured/BoxVertexColors/BoxVertexColors.glb", 12},
        {"nested/VH_M_Kidney_R.glb", 84088},
        {"nested/VH_M_Heart.glb", 164119},
        {"nested/IridescentDishWithOlives/IridescentDishWithOlives.gltf", 24448},
        {"nested/2CylinderEngine.glb", 121496},
    };
    size_t seen = 0;
    for (const auto& entry : fs::recursive_directory_iterator(kShared)) {
        const std::string ext = entry.path().extension().string();
        if (ext != ".gltf" && ext != ".glb") continue;
        const std::string rel = fs::relative(entry.path(), kShared).string();
        SCOPED_TRACE(rel);
        ASSERT_TRUE(readme.count(rel)) << "not in the README table";
        ++seen;
        std::vector<metamer::MeshPart> parts;
        ASSERT_NO_THROW(parts = metamer::readMesh(entry.path().string()));
        size_t triangles = 0;
        for (const auto& p : parts) {
            triangles += p.triangles.size();
            for (const auto& t : p.textures)
                EXPECT_TRUE(fs::exists(t.path)) << t.path;
        }
        EXPECT_EQ(triangles, readme.at(rel));
        if (rel == "nested/VH_M_Kidney_R.glb") {
            EXPECT_EQ(parts.size(), 24u);
        }

        metamer::MeshReadOptions whole;
        whole.splitParts = false;
        const auto one = metamer::readMesh(entry.path().string(), whole);
        ASSERT_EQ(one.size(), 1u);
        EXPECT_EQ(one[0].triangles.size(), readme.at(rel));
    }
    EXPECT_EQ(seen, readme.size());
}

// Random byte edits and truncations of real files: every outcome is parts or an InputError,
// never a crash or another exception (the reader checks every range itself).
TEST_F(GltfReader, MutatedFilesGivePartsOrInputErrors) {
    const std::vector<std::pair<std::string, std::string>> sources = {
        {kData + "/BoxVertexColors/BoxVertexColors.glb", "case.glb"},
        {vertexColorFile("03"), "case.gltf"}};
    fs::copy_file(kData + "/AssetGenerator/Mesh_PrimitiveVertexColor/"
                          "Mesh_PrimitiveVertexColor_03.bin",
                  path("Mesh_PrimitiveVertexColor_03.bin"));
    uint32_t state = 7;
    auto rnd = [&] { return (state = state * 1664525u + 1013904223u) >> 8; };
    for (const auto& [source, name] : sources) {
        const std::vector<unsigned char> original = readBytes(source);
        size_t parsed = 0, refused = 0;
        for (int iter = 0; iter < 300; ++iter) {
            std::vector<unsigned char> b = original;
            for (uint32_t k = 0, n = 1 + rnd() % 8; k < n; ++k) {
                const size_t at = rnd() % b.size();
                switch (rnd() % 4) {
                case 0:
                    b[at] = (unsigned char)(rnd());
                    break;
                case 1:
                    b[at] = (unsigned char)("0123456789-.e,:[]{}\""[rnd() % 20]);
                    break;
                case 2:
                    b.resize(at + 1);
                    break;
                default:
                    b[at] ^= (unsigned char)(1u << (rnd() % 8));
                }
            }
            writeBytes(path(name), b);
            try {
                metamer::readMesh(path(name));
                ++parsed;
            } catch (const metamer::InputError&) {
                ++refused;
            }
        }
        EXPECT_EQ(parsed + refused, 300u);
        EXPECT_GT(refused, 0u) << "mutations that break the file must be refused";
    }
}
