// The fast indexed PNG encoder of export (pipeline/export/IndexedPngEncoder.h): every image it
// writes must decode, through OpenImageIO's libpng/zlib (an independent decoder that checks the
// zlib Adler-32 and the chunk CRCs), to exactly the table colours of its indices.
#include "../../pipeline/export/Png.h"

#include "ExportTestUtil.h"

#include <metamer/core/Error.h>

#include <gtest/gtest.h>

#include <random>

namespace metamer {
namespace {

/// J750-like colours with a translucent clear; index 0 is the transparent background.
std::vector<uint32_t> table() {
    const uint8_t rgba[7][4] = {{0, 0, 0, 0},       {0, 158, 224, 255}, {224, 0, 124, 255},
                                {255, 230, 0, 255}, {30, 30, 30, 255},  {245, 245, 245, 255},
                                {210, 230, 235, 40}};
    std::vector<uint32_t> t;
    for (const auto& c : rgba)
        t.push_back(detail::packRgba(c));
    return t;
}

/// Encodes index (width × height, row 0 first), decodes the file and compares every pixel and
/// the per-index counts with a direct evaluation.
/// Returns the PNG bytes; scratch: the encoder's borrowed work buffers, if any.
std::vector<uint8_t> roundTrip(int width, int height, const std::vector<uint8_t>& index,
                               const std::string& what,
                               detail::IndexedPngEncoder::Scratch* scratch = nullptr) {
    const std::vector<uint32_t> colours = table();
    detail::IndexedPngEncoder encoder(width, height, colours, scratch);
    for (int y = 0; y < height; ++y)
        encoder.addRow(index.data() + size_t(y) * size_t(width));
    std::array<uint64_t, 256> expectedCounts{};
    for (uint8_t m : index)
        ++expectedCounts[m];
    EXPECT_EQ(encoder.counts(), expectedCounts) << what;
    const std::vector<uint8_t> png = encoder.finish();

    test::TempDir dir;
    const std::string file = (dir / "layer.png").string();
    detail::writeFileBytes(file, png, "test");
    const detail::PngHeader h = detail::readPngHeader(file, "test");
    EXPECT_EQ(h.colorType, 6) << what; // RGBA, never a palette
    EXPECT_EQ(h.bitDepth, 8) << what;
    std::vector<uint32_t> decoded(size_t(width) * size_t(height));
    detail::readRgbaPng(file, width, height, reinterpret_cast<uint8_t*>(decoded.data()), "test");
    size_t wrong = 0;
    for (size_t i = 0; i < index.size(); ++i)
        wrong += decoded[i] != (index[i] < colours.size() ? colours[index[i]] : 0u);
    EXPECT_EQ(wrong, 0u) << what;
    return png;
}

TEST(PngEncoder, NoiseRunsAndEdgeCasesDecodeExactly) {
    std::mt19937 rng(5);
    // Halftone-like noise, a few colours, every run short.
    {
        const int w = 257, h = 31;
        std::vector<uint8_t> idx(size_t(w) * h);
        for (auto& v : idx)
            v = uint8_t(rng() % 7);
        roundTrip(w, h, idx, "noise");
    }
    // Runs of every length 1..600 (match lengths around the 258-byte limit and remainders of
    // 1 and 2 bytes), alternating colours, rows of odd width.
    {
        const int w = 1237, h = 40;
        std::vector<uint8_t> idx(size_t(w) * h);
        size_t i = 0;
        int len = 1;
        uint8_t m = 0;
        while (i < idx.size()) {
            for (int k = 0; k < len && i < idx.size(); ++k)
                idx[i++] = m;
            m = uint8_t((m + 1 + rng() % 3) % 7);
            len = len % 600 + 1;
        }
        roundTrip(w, h, idx, "runs");
    }
    // Rows wider than deflate's 32 KiB window: a colour last seen more than 32768 bytes back
    // must be written as literals.
    {
        const int w = 9001, h = 3;
        std::vector<uint8_t> idx(size_t(w) * h, 0);
        for (int y = 0; y < h; ++y) {
            idx[size_t(y) * w] = 3;
            idx[size_t(y) * w + w - 1] = 3;
            idx[size_t(y) * w + w / 2] = uint8_t(1 + y);
        }
        roundTrip(w, h, idx, "wide");
    }
    // More than 2^16 tokens: several deflate blocks, each with its own codes (two-colour noise
    // in the top half, seven colours below).
    {
        const int w = 600, h = 300;
        std::vector<uint8_t> idx(size_t(w) * h);
        for (size_t i = 0; i < idx.size(); ++i)
            idx[i] = uint8_t(i < idx.size() / 2 ? 5 + rng() % 2 : rng() % 7);
        roundTrip(w, h, idx, "several blocks");
    }
    roundTrip(1, 1, {6}, "one pixel");
    roundTrip(3, 2, {0, 0, 0, 0, 0, 0}, "background only");
    // Indices beyond the table are counted and decode as RGBA 0 (the writer rejects them).
    roundTrip(4, 1, {1, 200, 200, 2}, "outside the table");
}

// Pattern matches copy runs of pixels from earlier in the window, same row or rows above, and
// are cut at both rows' ends; the long key of the last pixels of a row reads past its end.
TEST(PngEncoder, PatternMatchesDecodeExactly) {
    std::mt19937 rng(11);
    // Two-colour noise (white/clear) and halftone-like noise at widths around the 4- and
    // 8-pixel keys and the 64-pixel match limit; enough rows to wrap the ring of rows.
    for (int w : {1, 2, 3, 4, 5, 7, 8, 9, 15, 16, 17, 63, 64, 65, 504, 2048}) {
        for (int colours : {2, 6}) {
            const int h = std::max(3, 40000 / w);
            std::vector<uint8_t> idx(size_t(w) * size_t(h));
            for (auto& v : idx)
                v = uint8_t(colours == 2 ? 5 + rng() % 2 : 1 + rng() % 6);
            roundTrip(w, h, idx, "noise w=" + std::to_string(w) + " c=" + std::to_string(colours));
        }
    }
    // Periodic rows (period 3..70 pixels, shifted per row): matches overlapping their source,
    // longer than 64 pixels, and from the rows above.
    for (int period : {3, 5, 8, 13, 64, 70}) {
        const int w = 1000, h = 20;
        std::vector<uint8_t> tile(static_cast<size_t>(period));
        for (auto& v : tile)
            v = uint8_t(rng() % 7);
        std::vector<uint8_t> idx(size_t(w) * h);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                idx[size_t(y) * w + x] = tile[size_t(x + 3 * y) % tile.size()];
        roundTrip(w, h, idx, "period " + std::to_string(period));
    }
    // Noise broken by runs of 1..40 pixels (around the 16-pixel run threshold), some reaching
    // the row end, and rows repeated from above (matches that run into a long run).
    {
        const int w = 301, h = 120;
        std::vector<uint8_t> idx(size_t(w) * h);
        for (int y = 0; y < h; ++y) {
            uint8_t* row = idx.data() + size_t(y) * w;
            if (y % 3 == 2) {
                std::copy(row - w, row, row);
                continue;
            }
            for (int x = 0; x < w;) {
                const int len = rng() % 4 ? 1 : 1 + int(rng() % 40);
                const uint8_t m = uint8_t(rng() % 3 ? rng() % 2 : 2 + rng() % 5);
                for (int k = 0; k < len && x < w; ++k)
                    row[x++] = m;
            }
        }
        roundTrip(w, h, idx, "noise and runs");
    }
}

// Two-colour noise must be coded by pattern matches, not pixel by pixel: about 2.3 bits per
// pixel here, where a 4-byte match per run of one colour needs about 3.6.
TEST(PngEncoder, TwoColourNoiseUsesPatternMatches) {
    std::mt19937 rng(3);
    const int w = 504, h = 252;
    std::vector<uint8_t> idx(size_t(w) * h);
    for (auto& v : idx)
        v = uint8_t(5 + rng() % 2);
    const std::vector<uint8_t> png = roundTrip(w, h, idx, "two-colour noise");
    EXPECT_LT(8.0 * double(png.size()) / double(idx.size()), 2.6);
}

// The export reuses one set of work buffers per thread for every layer: what an earlier,
// larger image left in them must not reach a later one. Each image must decode exactly and
// equal, byte for byte, the encoding with fresh buffers.
TEST(PngEncoder, ReusedScratchGivesTheSameBytes) {
    std::mt19937 rng(9);
    auto noise = [&](int w, int h, int colours) {
        std::vector<uint8_t> idx(size_t(w) * size_t(h));
        for (auto& v : idx)
            v = uint8_t(rng() % unsigned(colours));
        return idx;
    };
    struct Image {
        int w, h;
        std::vector<uint8_t> idx;
    };
    // A wide image, then narrower ones: what the wide rows left in the ring of rows lies past
    // the narrow rows' ends, where the encoder reads (and must ignore) a word.
    auto zeroEnds = [](std::vector<uint8_t> idx, int w) {
        for (size_t i = 0; i < idx.size(); ++i)
            if (int(i % size_t(w)) >= w - 9) idx[i] = 0;
        return idx;
    };
    const std::vector<Image> images = {{600, 300, noise(600, 300, 7)}, // several blocks
                                       {57, 13, noise(57, 13, 3)},
                                       {1, 1, {4}},
                                       {800, 200, noise(800, 200, 2)},
                                       {3, 2, std::vector<uint8_t>(6, 0)},
                                       {2000, 40, noise(2000, 40, 2)},
                                       {503, 60, zeroEnds(noise(503, 60, 2), 503)},
                                       {9, 300, zeroEnds(noise(9, 300, 2), 9)}};
    detail::IndexedPngEncoder::Scratch scratch;
    for (size_t k = 0; k < images.size(); ++k) {
        const Image& im = images[k];
        const std::string what = "image " + std::to_string(k);
        const std::vector<uint8_t> reused = roundTrip(im.w, im.h, im.idx, what, &scratch);
        EXPECT_EQ(reused, roundTrip(im.w, im.h, im.idx, what)) << what;
    }
}

TEST(PngEncoder, MisuseIsAnError) {
    detail::IndexedPngEncoder encoder(2, 1, table());
    EXPECT_THROW(encoder.finish(), Error);
    detail::IndexedPngEncoder full(2, 1, table());
    const uint8_t row[2] = {1, 1};
    full.addRow(row);
    EXPECT_THROW(full.addRow(row), Error);
}

} // namespace
} // namespace metamer
