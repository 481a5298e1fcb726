#include <metamer/core/Error.h>
#include <metamer/io/TextureSampler.h>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

using namespace metamer;
namespace fs = std::filesystem;

namespace {

/// A fresh folder under the system temp folder, removed afterwards.
class TempDir {
public:
    TempDir() {
        std::random_device rd;
        mPath = fs::temp_directory_path() / ("metamer-texsampler-" + std::to_string(rd()));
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

/// Writes 8- or 16-bit pixels as they are: OIIO's PNG writer would otherwise treat the data as
/// premultiplied and divide it by alpha.
template <typename T>
void writeImage(const fs::path& path, int w, int h, int channels, const std::vector<T>& pixels) {
    auto out = OIIO::ImageOutput::create(path.string());
    ASSERT_TRUE(out) << OIIO::geterror();
    OIIO::ImageSpec spec(w, h, channels, OIIO::TypeDesc(OIIO::BaseTypeFromC<T>::value));
    spec.attribute("oiio:UnassociatedAlpha", 1);
    ASSERT_TRUE(out->open(path.string(), spec)) << out->geterror();
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc(OIIO::BaseTypeFromC<T>::value), pixels.data()));
    ASSERT_TRUE(out->close());
}

/// What is in the file, read without associating alpha (checks the writer kept the bytes).
std::vector<uint8_t> readBack(const fs::path& path) {
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = OIIO::ImageInput::open(path.string(), &config);
    EXPECT_TRUE(in);
    if (!in) return {};
    const OIIO::ImageSpec& spec = in->spec();
    std::vector<uint8_t> pixels(size_t(spec.width) * spec.height * spec.nchannels);
    EXPECT_TRUE(in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, pixels.data()));
    return pixels;
}

constexpr int kW = 4, kH = 4;

/// A 4x4 RGBA texture whose texels all differ, with alpha from 0 to 1 (row-major, top row
/// first, as image files store them).
std::vector<uint8_t> rgbaTexels() {
    std::vector<uint8_t> p;
    for (int j = 0; j < kH; ++j)
        for (int i = 0; i < kW; ++i) {
            p.push_back(uint8_t(10 + 60 * i));
            p.push_back(uint8_t(200 - 40 * j));
            p.push_back(uint8_t(17 * (i + j) + 3));
            p.push_back(uint8_t(17 * (4 * j + i))); // 0 (clear) .. 255 (opaque)
        }
    return p;
}

glm::vec4 texel(const std::vector<uint8_t>& p, int i, int j) {
    const size_t o = 4 * (size_t(j) * kW + size_t(i));
    return glm::vec4(p[o], p[o + 1], p[o + 2], p[o + 3]) / 255.0f;
}

/// OBJ convention: v = 0 is the bottom row; texel (i, j) counts j from the top.
glm::vec2 centreUv(int i, int j) {
    return {(i + 0.5f) / kW, 1.0f - (j + 0.5f) / kH};
}

void expectColor(const glm::vec4& got, const glm::vec4& want, const std::string& where) {
    // 8-bit texels converted to float: equal up to float rounding of k/255.
    for (int c = 0; c < 4; ++c)
        EXPECT_NEAR(got[c], want[c], 1e-6f) << where << " channel " << c;
}

// --- a hand-made palette PNG (OIIO does not write palette PNGs) ----------------------------

uint32_t crc32(const std::string& bytes) {
    uint32_t crc = 0xffffffffu;
    for (const unsigned char b : bytes) {
        crc ^= b;
        for (int k = 0; k < 8; ++k)
            crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

std::string bigEndian32(uint32_t v) {
    return {char(v >> 24), char(v >> 16), char(v >> 8), char(v)};
}

std::string pngChunk(const std::string& type, const std::string& data) {
    return bigEndian32(uint32_t(data.size())) + type + data + bigEndian32(crc32(type + data));
}

/// A zlib stream of one stored (uncompressed) deflate block: valid PNG image data.
std::string zlibStored(const std::string& raw) {
    uint32_t a = 1, b = 0;
    for (const unsigned char c : raw) {
        a = (a + c) % 65521;
        b = (b + a) % 65521;
    }
    const uint16_t len = uint16_t(raw.size()), nlen = uint16_t(~len);
    std::string out = "\x78\x01";
    out += '\x01';
    out += char(len & 0xff);
    out += char(len >> 8);
    out += char(nlen & 0xff);
    out += char(nlen >> 8);
    return out + raw + bigEndian32((b << 16) | a);
}

/// A 4x4 8-bit palette image with a tRNS chunk (per-entry alpha).
void writePalettePng(const fs::path& path, const std::vector<std::array<uint8_t, 4>>& palette,
                     const std::array<uint8_t, 16>& indices) {
    std::string ihdr = bigEndian32(kW) + bigEndian32(kH);
    ihdr += char(8); // bit depth
    ihdr += char(3); // colour type: palette
    ihdr += std::string(3, '\0');
    std::string plte, trns, raw;
    for (const auto& e : palette) {
        plte += char(e[0]);
        plte += char(e[1]);
        plte += char(e[2]);
        trns += char(e[3]);
    }
    for (int j = 0; j < kH; ++j) {
        raw += '\0'; // filter: none
        for (int i = 0; i < kW; ++i)
            raw += char(indices[size_t(j * kW + i)]);
    }
    const std::string png = std::string("\x89PNG\r\n\x1a\n", 8) + pngChunk("IHDR", ihdr) +
                            pngChunk("PLTE", plte) + pngChunk("tRNS", trns) +
                            pngChunk("IDAT", zlibStored(raw)) + pngChunk("IEND", "");
    std::ofstream(path, std::ios::binary) << png;
}

} // namespace

TEST(TextureSampler, TexelCentresReturnTexelsAndMidpointsTheBilinearMean) {
    TempDir dir;
    const auto pixels = rgbaTexels();
    writeImage(dir / "t.png", kW, kH, 4, pixels);
    ASSERT_EQ(readBack(dir / "t.png"), pixels);

    TextureSampler sampler;
    TextureRef ref;
    ref.path = (dir / "t.png").string();
    const int h = sampler.open(ref, "test");
    for (int j = 0; j < kH; ++j)
        for (int i = 0; i < kW; ++i)
            expectColor(sampler.sample(h, centreUv(i, j)), texel(pixels, i, j),
                        "texel " + std::to_string(i) + "," + std::to_string(j));
    // Between two texels in a row, in a column, and at the corner of four.
    for (int j = 0; j + 1 < kH; ++j)
        for (int i = 0; i + 1 < kW; ++i) {
            const glm::vec2 c = centreUv(i, j);
            const glm::vec2 right(c.x + 0.5f / kW, c.y), below(c.x, c.y - 0.5f / kH);
            const glm::vec2 corner(right.x, below.y);
            const glm::vec4 t00 = texel(pixels, i, j), t10 = texel(pixels, i + 1, j);
            const glm::vec4 t01 = texel(pixels, i, j + 1), t11 = texel(pixels, i + 1, j + 1);
            expectColor(sampler.sample(h, right), (t00 + t10) * 0.5f, "row midpoint");
            expectColor(sampler.sample(h, below), (t00 + t01) * 0.5f, "column midpoint");
            expectColor(sampler.sample(h, corner), (t00 + t10 + t01 + t11) * 0.25f, "corner");
        }
}

TEST(TextureSampler, AlphaIsNotPremultiplied) {
    TempDir dir;
    // RGB far from zero where alpha is 0.5, 0.2 and 0: premultiplied values would be smaller.
    const std::vector<uint8_t> pixels = {200, 100, 50,  128, 240, 180, 90, 51,
                                         250, 250, 250, 0,   30,  60,  90, 255};
    writeImage(dir / "a.png", 2, 2, 4, pixels);
    ASSERT_EQ(readBack(dir / "a.png"), pixels);
    TextureSampler sampler;
    TextureRef ref;
    ref.path = (dir / "a.png").string();
    const int h = sampler.open(ref, "test");
    for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 2; ++i) {
            const size_t o = 4 * size_t(j * 2 + i);
            const glm::vec4 want =
                glm::vec4(pixels[o], pixels[o + 1], pixels[o + 2], pixels[o + 3]) / 255.0f;
            expectColor(sampler.sample(h, {(i + 0.5f) / 2, 1.0f - (j + 0.5f) / 2}), want,
                        "texel " + std::to_string(i) + "," + std::to_string(j));
        }
}

TEST(TextureSampler, FlipVAndWrapModes) {
    TempDir dir;
    const auto pixels = rgbaTexels();
    writeImage(dir / "t.png", kW, kH, 4, pixels);
    TextureSampler sampler;
    TextureRef ref;
    ref.path = (dir / "t.png").string();
    const int repeat = sampler.open(ref, "test");
    ref.wrapS = ref.wrapT = TextureWrap::ClampToEdge;
    const int clamp = sampler.open(ref, "test");
    ref.wrapS = ref.wrapT = TextureWrap::MirroredRepeat;
    const int mirror = sampler.open(ref, "test");
    ref.wrapS = ref.wrapT = TextureWrap::Repeat;
    ref.flipV = true;
    const int flipped = sampler.open(ref, "test");
    EXPECT_EQ(sampler.open(ref, "test"), flipped) << "the same reference is opened once";

    for (int j = 0; j < kH; ++j)
        for (int i = 0; i < kW; ++i) {
            const glm::vec2 c = centreUv(i, j);
            const glm::vec4 t = texel(pixels, i, j);
            expectColor(sampler.sample(repeat, c + glm::vec2(2.0f, -1.0f)), t, "repeat");
            // flipV: v = 0 is the top row, so texel row j is at v = (j + 0.5) / H.
            expectColor(sampler.sample(flipped, {c.x, (j + 0.5f) / kH}), t, "flipV");
            // Mirrored across u = 1: u = 1 + d shows the texel at 1 - d.
            expectColor(sampler.sample(mirror, {2.0f - c.x, c.y}), t, "mirror");
        }
    // Clamp: far outside returns the edge texels.
    expectColor(sampler.sample(clamp, {5.0f, 5.0f}), texel(pixels, kW - 1, 0), "clamp +");
    expectColor(sampler.sample(clamp, {-3.0f, -3.0f}), texel(pixels, 0, kH - 1), "clamp -");
    // Repeat at the seam u = 0 mixes the first and the last column.
    const glm::vec2 seam(0.0f, centreUv(0, 1).y);
    expectColor(sampler.sample(repeat, seam),
                (texel(pixels, 0, 1) + texel(pixels, kW - 1, 1)) * 0.5f, "repeat seam");
    expectColor(sampler.sample(clamp, seam), texel(pixels, 0, 1), "clamp seam");
}

TEST(TextureSampler, GreyGreyAlphaRgbAnd16Bit) {
    TempDir dir;
    const std::vector<uint8_t> grey = {0, 85, 170, 255};
    const std::vector<uint8_t> greyAlpha = {10, 255, 90, 128, 170, 0, 250, 64};
    const std::vector<uint8_t> rgb = {255, 0, 0, 0, 255, 0, 0, 0, 255, 20, 40, 60};
    const std::vector<uint16_t> deep = {0,     1, 65534, 65535, 1000, 30000, 40000, 50000,
                                        65535, 0, 12345, 65535, 7,    8,     9,     10};
    writeImage(dir / "g.png", 2, 2, 1, grey);
    writeImage(dir / "ga.png", 2, 2, 2, greyAlpha);
    writeImage(dir / "rgb.png", 2, 2, 3, rgb);
    writeImage(dir / "deep.png", 2, 2, 4, deep);
    TextureSampler sampler;
    auto open = [&](const char* name) {
        TextureRef ref;
        ref.path = (dir / name).string();
        return sampler.open(ref, "test");
    };
    const int g = open("g.png"), ga = open("ga.png"), c = open("rgb.png"), d = open("deep.png");
    for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 2; ++i) {
            const glm::vec2 uv((i + 0.5f) / 2, 1.0f - (j + 0.5f) / 2);
            const size_t k = size_t(j * 2 + i);
            const float v = grey[k] / 255.0f;
            expectColor(sampler.sample(g, uv), glm::vec4(v, v, v, 1.0f), "grey");
            const float w = greyAlpha[2 * k] / 255.0f;
            expectColor(sampler.sample(ga, uv), glm::vec4(w, w, w, greyAlpha[2 * k + 1] / 255.0f),
                        "grey+alpha");
            expectColor(sampler.sample(c, uv),
                        glm::vec4(rgb[3 * k], rgb[3 * k + 1], rgb[3 * k + 2], 255.0f) / 255.0f,
                        "rgb");
            const glm::vec4 want =
                glm::vec4(deep[4 * k], deep[4 * k + 1], deep[4 * k + 2], deep[4 * k + 3]) /
                65535.0f;
            const glm::vec4 got = sampler.sample(d, uv);
            // 1/65535 steps must survive: an 8-bit path would lose them.
            for (int ch = 0; ch < 4; ++ch)
                EXPECT_NEAR(got[ch], want[ch], 1e-7f) << "16-bit " << k;
        }
}

TEST(TextureSampler, PaletteWithTransparencyExpandsToRgba) {
    TempDir dir;
    const std::vector<std::array<uint8_t, 4>> palette = {
        {255, 0, 0, 255}, {0, 128, 255, 128}, {12, 34, 56, 0}, {200, 200, 10, 77}};
    const std::array<uint8_t, 16> indices = {0, 1, 2, 3, 3, 2, 1, 0, 1, 1, 0, 0, 2, 3, 2, 3};
    writePalettePng(dir / "p.png", palette, indices);
    TextureSampler sampler;
    TextureRef ref;
    ref.path = (dir / "p.png").string();
    const int h = sampler.open(ref, "test");
    for (int j = 0; j < kH; ++j)
        for (int i = 0; i < kW; ++i) {
            const auto& e = palette[indices[size_t(j * kW + i)]];
            expectColor(sampler.sample(h, centreUv(i, j)),
                        glm::vec4(e[0], e[1], e[2], e[3]) / 255.0f,
                        "palette texel " + std::to_string(i) + "," + std::to_string(j));
        }
}

TEST(TextureSampler, MissingOrBrokenFileIsAnInputErrorNamingIt) {
    TempDir dir;
    TextureSampler sampler;
    TextureRef ref;
    ref.path = (dir / "nope.png").string();
    try {
        sampler.open(ref, "read mesh: cow.obj");
        FAIL() << "no error";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("cow.obj"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("nope.png"), std::string::npos) << e.what();
    }
    std::ofstream(dir / "broken.png", std::ios::binary) << "this is not an image at all";
    ref.path = (dir / "broken.png").string();
    try {
        sampler.open(ref, "read mesh: cow.obj");
        FAIL() << "no error";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("broken.png"), std::string::npos) << e.what();
    }
}

TEST(TextureSampler, ConcurrentSamplesEqualSerialOnes) {
    TempDir dir;
    const auto pixels = rgbaTexels();
    writeImage(dir / "t.png", kW, kH, 4, pixels);
    TextureSampler sampler;
    TextureRef ref;
    ref.path = (dir / "t.png").string();
    const int h = sampler.open(ref, "test");
    std::vector<glm::vec2> uvs;
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(-1.0f, 2.0f);
    for (int i = 0; i < 2000; ++i)
        uvs.emplace_back(u(rng), u(rng));
    std::vector<glm::vec4> serial;
    for (const auto& uv : uvs)
        serial.push_back(sampler.sample(h, uv));
    std::atomic<int> mismatches{0};
    std::vector<std::thread> threads;
    for (int t = 0; t < 8; ++t)
        threads.emplace_back([&] {
            for (size_t i = 0; i < uvs.size(); ++i)
                if (sampler.sample(h, uvs[i]) != serial[i]) ++mismatches;
        });
    for (auto& t : threads)
        t.join();
    EXPECT_EQ(mismatches.load(), 0);
}
