/// @file IndexedPngEncoder.h
/// @brief Internal: the layer PNG encoder of export (a deflate stream made for material slices).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace metamer {
namespace detail {

/// A fast encoder of 8-bit RGBA PNGs whose pixels come from a table of at most 256 colours,
/// fed one row of table indices at a time (material slices: a few colours, long runs of
/// background and white, halftone noise near the surface). It writes a valid zlib stream of
/// dynamic-Huffman deflate blocks (RFC 1951 §3.2.7, one per 2^16 tokens) without a general
/// match search. Matches copy whole pixels and are found on the indices, not the RGBA bytes;
/// the rows of deflate's 32 KiB window are kept, as indices, in a ring:
///  - a run of at least 16 equal pixels costs its first pixel plus matches at distance 4
///    (≤ 258 bytes each), and its Adler-32 is updated in closed form, so an empty or solid row
///    costs O(runs), not O(pixels);
///  - elsewhere (noise) the next 8, then the next 4 indices are looked up in two small hash
///    tables of the positions where earlier tokens began; a verified hit within the window is
///    one match of 4 L bytes, extended as far as the indices agree (8 per step). In
///    two-colour noise a token then covers about 8 pixels, where a pixel-by-pixel coding
///    needs about 1.5 tokens per 2 pixels;
///  - without a hit, the run's first pixel is a 4-byte match to the last pixel of the same
///    colour when that one lies within the window (else four literals), then the run.
/// The Adler-32 and the counts of the noise between long runs are summed in one loop per span.
/// Tokens carry their Huffman symbols and extra bits, and the histograms are counted as they
/// are made, so a block is written in one pass.
/// Row filter 0 (none): the matches already exploit the repetition the predictors would.
/// Equal input gives equal bytes (nothing depends on what borrowed buffers held before); any
/// PNG decoder reads it (tests decode it with OIIO/libpng).
class IndexedPngEncoder {
public:
    /// Work buffers an encoder may borrow, so that encoding many images on one thread does
    /// not allocate, zero and page-fault a few hundred KB per image (they hold the worst-case
    /// room of a deflate block). The contents between uses do not matter.
    struct Scratch {
        std::vector<uint8_t> out;
        std::vector<uint32_t> tokens;
        std::vector<uint8_t> rows;      ///< the indices of the rows within the window (a ring)
        std::vector<uint32_t> patterns; ///< hash tables: where a pixel pattern last began
    };
    /// table[i]: RGBA of index i, packed as packRgba (r in the low byte); indices beyond the
    /// table's size are counted but encoded as RGBA 0. scratch: borrowed buffers (one encoder
    /// at a time), or none.
    IndexedPngEncoder(int width, int height, const std::vector<uint32_t>& table,
                      Scratch* scratch = nullptr);
    IndexedPngEncoder(const IndexedPngEncoder&) = delete; // holds references to its buffers
    IndexedPngEncoder& operator=(const IndexedPngEncoder&) = delete;
    /// Appends the next image row (row 0 first): width indices.
    void addRow(const uint8_t* index);
    /// Pixels per index over the rows added so far.
    const std::array<uint64_t, 256>& counts() const;
    /// The complete PNG file (exactly its bytes); all height rows must have been added.
    std::vector<uint8_t> finish();

private:
    void put(uint64_t bits, int count);
    void adlerRun(uint8_t m, uint64_t k);
    void sumPixels(const uint8_t* row, int begin, int end);
    void writeBlock(bool final);
    void reserveOut(size_t bytes); // mOut.size() ≥ bytes, never shrinking
    void append(const uint8_t* bytes, size_t count);
    void appendBe32(uint32_t v);

    static constexpr size_t kBlockTokens = size_t(1) << 16; // tokens per deflate block

    int mWidth, mHeight, mRows = 0;
    int64_t mStride; // bytes per row in the stream: 1 + 4·width
    int mRowShift;   // log2 of the ring's bytes per row (≥ width + 8)
    int mRingRows;   // rows in the ring (a power of two)
    std::array<uint32_t, 256> mRgba{};
    std::array<uint32_t, 256> mSum{}, mWeight{}; // Σ bytes, Σ c·byte_c (c = 0..3)
    std::array<uint64_t, 256> mAdlerTerms{};     // Σ bytes | (4 Σ bytes − Σ c·byte_c) << 32
    Scratch mOwn;                                // the buffers when none are borrowed
    std::vector<uint32_t>& mTokens;              // literals and matches of the open block
    uint8_t* mRing;                              // Scratch::rows
    uint32_t* mPatterns;                         // Scratch::patterns, or none
    size_t mTokenCount = 0;                      // tokens of the open block
    std::array<uint32_t, 286> mLitFreq{};        // the open block's histograms
    std::array<uint32_t, 31> mDistFreq{};        // [30]: literals (no distance)
    std::array<int64_t, 256> mLast{};            // stream offset of each colour's last pixel
    // Pixels per index, counted in 4 lanes by column so that a run of one index does not wait
    // on the store of its last increment; summed into mCounts by counts().
    std::array<std::array<uint64_t, 256>, 4> mLaneCounts{};
    mutable std::array<uint64_t, 256> mCounts{};
    std::vector<uint8_t>& mOut; // the PNG so far in [0, mPos), then room
    size_t mPos = 0;            // bytes of mOut in use (the rest: room)
    uint64_t mBits = 0;
    int mBitCount = 0;
    int64_t mOffset = 0;     // uncompressed stream offset
    uint64_t mA = 1, mB = 0; // Adler-32, reduced lazily
    uint64_t mPending = 0;   // pixels added since the last reduction
};

} // namespace detail
} // namespace metamer
