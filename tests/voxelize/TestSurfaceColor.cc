// Tests of detail::SurfaceColor (pipeline/voxelize/SurfaceColor.h): the Mesh.h colour model's
// product material × texture × vertex × face colour, and the material's alpha mode applied to
// that product per point (so per texel). The oracle is the product computed here by hand from
// the texels, colours and barycentric weights.
#include "../../pipeline/voxelize/SurfaceColor.h"

#include <metamer/io/Mesh.h>
#include <metamer/io/TextureSampler.h>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

using namespace metamer;
namespace fs = std::filesystem;
using Mode = Material::AlphaMode;

namespace {

/// A fresh folder under the system temp folder, removed afterwards.
class TempDir {
public:
    TempDir() {
        std::random_device rd;
        mPath = fs::temp_directory_path() / ("metamer-surfacecolor-" + std::to_string(rd()));
        fs::create_directories(mPath);
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(mPath, ec);
    }
    fs::path operator/(const std::string& name) const { return mPath / name; }

private:
    fs::path mPath;
};

/// 2×2 RGBA texels, row-major, top row first (as the file stores them). Alphas 0.8, 0.4 on top
/// and 1, 0 below, so the products fall on both sides of kCutoff.
const std::array<uint8_t, 16> kTexels = {200, 100, 50,  204, 20, 220, 120, 102,
                                         255, 255, 255, 255, 60, 30,  240, 0};

glm::vec4 texel(int i, int j) {
    const size_t o = 4 * (size_t(j) * 2 + size_t(i));
    return glm::vec4(kTexels[o], kTexels[o + 1], kTexels[o + 2], kTexels[o + 3]) / 255.0f;
}

/// Writes the texels as they are: without oiio:UnassociatedAlpha OIIO's PNG writer would take
/// them as premultiplied and divide RGB by A.
void writeTexture(const fs::path& path) {
    auto out = OIIO::ImageOutput::create(path.string());
    ASSERT_TRUE(out) << OIIO::geterror();
    OIIO::ImageSpec spec(2, 2, 4, OIIO::TypeDesc::UINT8);
    spec.attribute("oiio:UnassociatedAlpha", 1);
    ASSERT_TRUE(out->open(path.string(), spec)) << out->geterror();
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, kTexels.data()));
    ASSERT_TRUE(out->close());
}

const glm::vec4 kBase(0.9f, 0.8f, 0.7f, 0.75f);
const glm::vec4 kVertex[3] = {
    {1.0f, 0.5f, 0.25f, 0.4f}, {0.5f, 1.0f, 1.0f, 0.4f}, {0.75f, 0.25f, 1.0f, 0.4f}};
const glm::vec4 kFace(1.0f, 0.9f, 0.6f, 0.8f);
/// Products' A are 0.24 × texel A = 0.24, 0.192 (above) and 0.096, 0 (below).
constexpr float kCutoff = 0.15f;

/// One triangle; corner uvs chosen so that the four texel centres lie on it (corner 0 and the
/// midpoints of its edges), where the bilinear sample is that texel.
MeshPart texturedTriangle(const std::string& texture) {
    MeshPart m;
    m.name = "triangle";
    m.sourceFile = "test";
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    m.triangles = {{0, 1, 2}};
    m.vertexColors.assign(std::begin(kVertex), std::end(kVertex));
    m.faceColors = {kFace};
    m.cornerTexcoords = {{0.25f, 0.25f}, {1.25f, 0.25f}, {0.25f, 1.25f}};
    TextureRef ref;
    ref.path = texture;
    ref.wrapS = ref.wrapT = TextureWrap::ClampToEdge;
    m.textures = {ref};
    Material mat;
    mat.name = "textured";
    mat.baseColor = kBase;
    mat.texture = 0;
    mat.alphaCutoff = kCutoff;
    m.materials = {mat};
    m.faceMaterial = {0};
    return m;
}

struct Probe {
    glm::dvec3 w;  ///< barycentric weights
    glm::vec4 tex; ///< the texel whose centre is there
};

/// Texel (i, j) counts j from the top; flipV is false, so v = 1 − (j + 0.5) / 2.
const Probe kProbes[4] = {{{1.0, 0.0, 0.0}, texel(0, 1)},
                          {{0.5, 0.5, 0.0}, texel(1, 1)},
                          {{0.5, 0.0, 0.5}, texel(0, 0)},
                          {{0.0, 0.5, 0.5}, texel(1, 0)}};

/// Mesh.h's product by hand.
glm::vec4 product(const Probe& p) {
    const glm::vec4 vertex =
        float(p.w.x) * kVertex[0] + float(p.w.y) * kVertex[1] + float(p.w.z) * kVertex[2];
    return kBase * p.tex * vertex * kFace;
}

void expectColor(const glm::vec4& got, const glm::vec4& want, const std::string& where) {
    // 8-bit texels as floats and a product of four factors <= 1: equal up to float rounding.
    for (int c = 0; c < 4; ++c)
        EXPECT_NEAR(got[c], want[c], 1e-6f) << where << " channel " << c;
}

std::string probeName(size_t k) {
    return "probe " + std::to_string(k);
}

/// A handful of barycentric points spread over the triangle (interior, not only texel centres).
std::vector<glm::dvec3> spreadWeights() {
    std::vector<glm::dvec3> out;
    for (int a = 0; a <= 8; ++a)
        for (int b = 0; a + b <= 8; ++b)
            out.emplace_back(a / 8.0, b / 8.0, (8 - a - b) / 8.0);
    return out;
}

class SurfaceColorTest : public ::testing::Test {
protected:
    void SetUp() override {
        writeTexture(mDir / "rgba.png");
        mTexture = (mDir / "rgba.png").string();
    }
    MeshPart withMode(Mode mode) const {
        MeshPart m = texturedTriangle(mTexture);
        m.materials[0].alphaMode = mode;
        return m;
    }

    TempDir mDir;
    std::string mTexture;
    TextureSampler mSampler;
};

} // namespace

// Keep (glTF BLEND, OBJ, PLY): RGBA is the product of all four sources, A included.
TEST_F(SurfaceColorTest, KeepGivesTheProduct) {
    const MeshPart mesh = withMode(Mode::Keep);
    const detail::SurfaceColor color(mesh, mSampler);
    for (size_t k = 0; k < 4; ++k)
        expectColor(color.at(0, kProbes[k].w), product(kProbes[k]), probeName(k));
    // The oracle does distinguish the texels: the products' A straddle the cutoff.
    EXPECT_GT(product(kProbes[0]).a, kCutoff);
    EXPECT_LT(product(kProbes[1]).a, kCutoff);
}

// Opaque (glTF OPAQUE): A = 1 even where the texture, factor, vertex and face colour all have
// A < 1 (and where the texel's A is 0); RGB is the product unchanged.
TEST_F(SurfaceColorTest, OpaqueForcesAlphaOneAndKeepsRgb) {
    const MeshPart keepMesh = withMode(Mode::Keep), opaqueMesh = withMode(Mode::Opaque);
    const detail::SurfaceColor keep(keepMesh, mSampler), opaque(opaqueMesh, mSampler);
    for (size_t k = 0; k < 4; ++k) {
        const glm::vec4 want = product(kProbes[k]);
        expectColor(opaque.at(0, kProbes[k].w), glm::vec4(glm::vec3(want), 1.0f), probeName(k));
    }
    for (const glm::dvec3& w : spreadWeights()) {
        const glm::vec4 k = keep.at(0, w), o = opaque.at(0, w);
        EXPECT_EQ(glm::vec3(o), glm::vec3(k));
        EXPECT_EQ(o.a, 1.0f);
    }
}

// Mask (glTF MASK): per texel, A = 1 where the product's A >= cutoff, else the product's A.
TEST_F(SurfaceColorTest, MaskThresholdsTheProductPerTexel) {
    const MeshPart keepMesh = withMode(Mode::Keep), maskMesh = withMode(Mode::Mask);
    const detail::SurfaceColor keep(keepMesh, mSampler), mask(maskMesh, mSampler);
    int above = 0, below = 0;
    for (size_t k = 0; k < 4; ++k) {
        glm::vec4 want = product(kProbes[k]);
        if (want.a >= kCutoff) {
            want.a = 1.0f;
            ++above;
        } else {
            ++below;
        }
        expectColor(mask.at(0, kProbes[k].w), want, probeName(k));
    }
    EXPECT_EQ(above, 2);
    EXPECT_EQ(below, 2);
    // Between texel centres too: the same rule on the interpolated product, RGB untouched.
    for (const glm::dvec3& w : spreadWeights()) {
        const glm::vec4 k = keep.at(0, w), m = mask.at(0, w);
        EXPECT_EQ(glm::vec3(m), glm::vec3(k));
        EXPECT_EQ(m.a, k.a >= kCutoff ? 1.0f : k.a);
    }
}

// The cutoff itself counts as drawn (glTF: "alpha >= alphaCutoff" is opaque). Without a texture
// the product's A is exactly 0.4f here, so the comparison is exact.
TEST_F(SurfaceColorTest, MaskAtTheCutoffIsOpaque) {
    MeshPart mesh = withMode(Mode::Mask);
    mesh.materials[0].texture = -1;
    mesh.materials[0].baseColor = glm::vec4(1.0f);
    mesh.faceColors.clear();
    const glm::dvec3 corner(1.0, 0.0, 0.0);
    mesh.materials[0].alphaCutoff = 0.4f;
    EXPECT_EQ(detail::SurfaceColor(mesh, mSampler).at(0, corner).a, 1.0f);
    mesh.materials[0].alphaCutoff = std::nextafter(0.4f, 1.0f);
    EXPECT_EQ(detail::SurfaceColor(mesh, mSampler).at(0, corner).a, 0.4f);
}

// A face without a material keeps the product of vertex and face colour (Keep), whatever the
// part's materials say.
TEST_F(SurfaceColorTest, FaceWithoutMaterialKeepsTheProduct) {
    MeshPart mesh = withMode(Mode::Opaque);
    mesh.faceMaterial = {-1};
    const detail::SurfaceColor color(mesh, mSampler);
    for (const glm::dvec3& w : spreadWeights()) {
        const glm::vec4 vertex =
            float(w.x) * kVertex[0] + float(w.y) * kVertex[1] + float(w.z) * kVertex[2];
        expectColor(color.at(0, w), vertex * kFace, "no material");
    }
}
