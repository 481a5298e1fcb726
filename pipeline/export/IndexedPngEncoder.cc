// The indexed PNG encoder (IndexedPngEncoder.h): rows of material indices → a zlib stream of
// dynamic-Huffman deflate blocks, written without a general match search.
#include "IndexedPngEncoder.h"
#include "Png.h"

#include <metamer/core/Error.h>

#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <limits>

namespace metamer {
namespace detail {

namespace {

// The bit writer and the run scanner read and write words little-endian.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "little-endian byte order assumed");

constexpr uint64_t kAdlerMod = 65521;
constexpr int64_t kWindow = 32768; // deflate's largest match distance

/// A Huffman code as deflate writes it: bit-reversed, since the bit stream is LSB-first but
/// codes are defined MSB-first (RFC 1951 §3.1.1).
uint32_t reversed(uint32_t code, int length) {
    uint32_t r = 0;
    for (int i = 0; i < length; ++i)
        r |= ((code >> i) & 1u) << (length - 1 - i);
    return r;
}

/// A token of a deflate block, with its Huffman symbols and extra bits already split out so
/// that the histogram and the writer need no look-ups by length or distance: the
/// literal/length symbol in bits 0..8, the distance symbol in bits 9..13 (kNoDistance for a
/// literal), the length's extra bits in bits 14..18 and the distance's in bits 19..31.
constexpr uint32_t kNoDistance = 30; // a literal's "distance symbol": a code of no bits
constexpr int kDistanceShift = 9, kLengthExtraShift = 14, kDistanceExtraShift = 19;

/// Extra bits of every length and distance symbol, and the length fields of a token for every
/// match length (3..258), RFC 1951 §3.2.5.
struct DeflateTables {
    uint8_t lengthExtraBits[286] = {};  // by literal/length symbol (0 for literals)
    uint8_t distanceExtraBits[31] = {}; // by distance symbol
    uint32_t lengthField[259] = {};
    DeflateTables() {
        static const int lengthBase[29] = {3,  4,  5,  6,   7,   8,   9,   10,  11, 13,
                                           15, 17, 19, 23,  27,  31,  35,  43,  51, 59,
                                           67, 83, 99, 115, 131, 163, 195, 227, 258};
        static const int lengthExtraCount[29] = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2,
                                                 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
        for (int c = 0; c < 29; ++c) {
            lengthExtraBits[257 + c] = uint8_t(lengthExtraCount[c]);
            const int end = c == 28 ? 259 : lengthBase[c + 1];
            for (int len = lengthBase[c]; len < end && len <= 258; ++len)
                lengthField[len] = uint32_t(257 + c) | uint32_t(len - lengthBase[c])
                                                           << kLengthExtraShift;
        }
        for (int c = 4; c < 30; ++c)
            distanceExtraBits[c] = uint8_t(c / 2 - 1);
    }
};

const DeflateTables gTables; // built at load time: no guard on the per-token path

/// The distance fields of a token for a distance of 3..32768 bytes (never 1 or 2 here: pixels
/// are 4 bytes apart). Symbol 2j + h covers [2^j + 1 + h 2^(j−1), …) with j − 1 extra bits
/// (RFC 1951 §3.2.5), i.e. j = ⌊log2(d − 1)⌋ and h the bit below it, so no table is needed.
inline uint32_t distanceFields(uint32_t distance) {
    const uint32_t v = distance - 1;
    const int j = 31 - __builtin_clz(v); // ≥ 1
    const uint32_t symbol = 2 * uint32_t(j) + ((v >> (j - 1)) & 1);
    const uint32_t extra = v & ((1u << (j - 1)) - 1);
    return symbol << kDistanceShift | extra << kDistanceExtraShift;
}

/// Code lengths of a Huffman code for freq[0..n) (0 for unused symbols), none longer than
/// limit: a Huffman tree, and while it is too deep, the same with halved frequencies (the
/// depth shrinks towards that of a balanced tree, ⌈log2 n⌉ ≤ limit). Needs ≥ 2 used symbols.
std::vector<uint8_t> huffmanLengths(std::vector<uint64_t> freq, int limit) {
    const int n = int(freq.size());
    std::vector<uint8_t> lengths(size_t(n), 0);
    for (;;) {
        // Nodes 0..n-1 are leaves; parents appended. Ties broken by node id: deterministic.
        std::vector<std::pair<uint64_t, int>> heap;
        std::vector<int> parent(size_t(n), -1);
        for (int i = 0; i < n; ++i)
            if (freq[size_t(i)]) heap.push_back({freq[size_t(i)], i});
        auto greater = [](const std::pair<uint64_t, int>& a, const std::pair<uint64_t, int>& b) {
            return a > b;
        };
        std::make_heap(heap.begin(), heap.end(), greater);
        int next = n;
        while (heap.size() > 1) {
            std::pop_heap(heap.begin(), heap.end(), greater);
            const auto a = heap.back();
            heap.pop_back();
            std::pop_heap(heap.begin(), heap.end(), greater);
            const auto b = heap.back();
            heap.pop_back();
            parent.push_back(-1);
            parent[size_t(a.second)] = parent[size_t(b.second)] = next;
            heap.push_back({a.first + b.first, next++});
            std::push_heap(heap.begin(), heap.end(), greater);
        }
        int deepest = 0;
        for (int i = 0; i < n; ++i) {
            int d = 0;
            if (freq[size_t(i)])
                for (int p = parent[size_t(i)]; p >= 0; p = parent[size_t(p)])
                    ++d;
            lengths[size_t(i)] = uint8_t(d);
            deepest = std::max(deepest, d);
        }
        if (deepest <= limit) return lengths;
        for (uint64_t& f : freq)
            if (f) f = (f + 1) / 2;
    }
}

/// Canonical codes (RFC 1951 §3.2.2) for the lengths, bit-reversed for the LSB-first stream.
std::vector<uint32_t> canonicalCodes(const std::vector<uint8_t>& lengths) {
    int count[16] = {}, nextCode[16] = {};
    for (uint8_t l : lengths)
        ++count[l];
    count[0] = 0;
    for (int bits = 1, code = 0; bits < 16; ++bits) {
        code = (code + count[bits - 1]) << 1;
        nextCode[bits] = code;
    }
    std::vector<uint32_t> codes(lengths.size(), 0);
    for (size_t i = 0; i < lengths.size(); ++i)
        if (lengths[i]) codes[i] = reversed(uint32_t(nextCode[lengths[i]]++), lengths[i]);
    return codes;
}

/// CRC-32 of a PNG chunk (ISO 3309): zlib's.
uint32_t crc32(const uint8_t* p, size_t n) {
    return uint32_t(::crc32_z(0, p, n));
}

/// End of the run of index m that starts at x (8 indices per step). Reads up to 7 bytes past
/// width: the ring's padding.
inline int runEnd(const uint8_t* row, int x, int width, uint8_t m) {
    const uint64_t pattern = 0x0101010101010101ull * m;
    for (int i = x + 1; i < width; i += 8) {
        uint64_t v;
        std::memcpy(&v, row + i, 8);
        v ^= pattern; // little-endian: the lowest set byte is the first differing index
        if (v) return std::min(width, i + __builtin_ctzll(v) / 8);
    }
    return width;
}

/// Runs at least this long (two words of equal indices) are coded as a run: distance 4 and
/// closed-form Adler-32, where a pattern match would need per-pixel sums.
constexpr int kLongRun = 16;
/// Patterns are looked up by their first 8 indices, then by their first 4: in two-colour noise
/// an 8-pixel pattern is usually within the window (256 kinds), and gives matches twice as long
/// as a 4-pixel one; in halftone noise of 6 colours it rarely is, and the 4-pixel table
/// catches most of the rest. The tables hold ring positions (row slot << row shift | column),
/// 32 bits; the long one is small, so that halftone noise, which fills it with useless keys,
/// leaves the short one and the ring in the L1 cache (measured with 12 bits: halftone noise
/// ~10 % slower, two-colour noise ~5 % faster).
constexpr int kLongPattern = 8, kShortPattern = 4;
constexpr int kLongBits = 10, kShortBits = 12; // log2 of the entries of each hash table
/// A deflate match is ≤ 258 bytes: at most 64 pixels.
constexpr int kMatchPixels = 64;

/// Bytes after each row in the ring, for the words read from any x < width.
constexpr int kRowPadding = 8;

inline uint64_t load64(const uint8_t* p) {
    uint64_t v;
    std::memcpy(&v, p, 8);
    return v;
}

/// Fibonacci hashing: the high bits of the product depend on every byte of the key.
template <int Bits> inline uint32_t patternHash(uint64_t key) {
    return uint32_t((key * 0x9e3779b97f4a7c15ull) >> (64 - Bits));
}

/// The open block's tokens and their histograms, as addRow keeps them (in registers).
struct TokenSink {
    uint32_t* next;
    uint32_t* litFreq;
    uint32_t* distFreq;
    void token(uint32_t t) {
        *next++ = t;
        ++litFreq[t & 0x1ff];
        ++distFreq[(t >> kDistanceShift) & 0x1f];
    }
    void literal(uint8_t byte) { token(byte | kNoDistance << kDistanceShift); }
    void match(uint32_t length, uint32_t distance) {
        token(gTables.lengthField[length] | distanceFields(distance));
    }
    /// length bytes (a run's pixels after its first) as matches at distance 4.
    void run(uint64_t length) {
        while (length > 0) {
            uint64_t c = std::min<uint64_t>(length, 258);
            if (length - c == 1 || length - c == 2) c = length - 3; // a match is ≥ 3 bytes
            match(uint32_t(c), 4);
            length -= c;
        }
    }
};

constexpr size_t kIdatStart = 8 + 25; // signature + IHDR chunk

} // namespace

IndexedPngEncoder::IndexedPngEncoder(int width, int height, const std::vector<uint32_t>& table,
                                     Scratch* scratch)
    : mWidth(width), mHeight(height), mTokens(scratch ? scratch->tokens : mOwn.tokens),
      mOut(scratch ? scratch->out : mOwn.out) {
    for (size_t i = 0; i < table.size() && i < 256; ++i)
        mRgba[i] = table[i];
    for (int i = 0; i < 256; ++i) {
        const uint32_t c = mRgba[size_t(i)];
        const uint32_t p[4] = {c & 0xff, (c >> 8) & 0xff, (c >> 16) & 0xff, c >> 24};
        mSum[size_t(i)] = p[0] + p[1] + p[2] + p[3];
        mWeight[size_t(i)] = p[1] + 2 * p[2] + 3 * p[3];
        mAdlerTerms[size_t(i)] =
            mSum[size_t(i)] | uint64_t(4 * mSum[size_t(i)] - mWeight[size_t(i)]) << 32;
    }
    mLast.fill(std::numeric_limits<int64_t>::min() / 2);

    // The ring keeps each row of the window at a power-of-two stride, so a pattern's position
    // (slot << mRowShift | x) gives its column and ring slot with masks; the rows a match may
    // reach back, (window + 4 width) / stride, plus the current one must fit, each followed by
    // kRowPadding bytes for the words read past its end.
    mStride = 1 + 4 * int64_t(width);
    mRowShift = 3;
    while ((int64_t(1) << mRowShift) < int64_t(width) + kRowPadding)
        ++mRowShift;
    mRingRows = 1;
    while (mRingRows < (kWindow + 4 * int64_t(width)) / mStride + 2)
        mRingRows *= 2;
    std::vector<uint8_t>& ring = scratch ? scratch->rows : mOwn.rows;
    const size_t ringBytes = size_t(mRingRows) << mRowShift;
    if (ring.size() < ringBytes) ring.resize(ringBytes);
    mRing = ring.data();
    // Every table entry must name a pixel of this image: the ring slot of an entry's row is
    // the slot of the row that many rows back (mod the ring), which is the row the ring holds
    // there once this image has written it. The first entries, row 0's last column, are behind
    // every pattern of row 0 (so rejected) and are row 0 from row 1 on.
    std::vector<uint32_t>& patterns = scratch ? scratch->patterns : mOwn.patterns;
    mPatterns = nullptr;
    if (ringBytes <= (size_t(1) << 32)) {
        patterns.assign((size_t(1) << kLongBits) + (size_t(1) << kShortBits),
                        uint32_t(std::max(width, 1) - 1));
        mPatterns = patterns.data();
    }

    static const uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    reserveOut(1024);
    append(kSignature, 8);
    appendBe32(13);
    const size_t ihdr = mPos;
    const uint8_t type[4] = {'I', 'H', 'D', 'R'};
    append(type, 4);
    appendBe32(uint32_t(width));
    appendBe32(uint32_t(height));
    // 8 bits, colour type 6 (RGBA), deflate, filter method 0, no interlace.
    const uint8_t fields[5] = {8, 6, 0, 0, 0};
    append(fields, 5);
    appendBe32(crc32(mOut.data() + ihdr, mPos - ihdr));
    appendBe32(0);                                            // IDAT length, set by finish()
    const uint8_t idat[6] = {'I', 'D', 'A', 'T', 0x78, 0x01}; // + zlib header: 32K, fastest
    append(idat, 6);
    // A row adds at most 5 tokens per pixel (a literal pixel and a run match) and the filter.
    const size_t tokenRoom = kBlockTokens + 5 * size_t(width) + 8;
    if (mTokens.size() < tokenRoom) mTokens.resize(tokenRoom);
}

void IndexedPngEncoder::reserveOut(size_t bytes) {
    // Grows geometrically and never shrinks: a borrowed buffer keeps its (touched) pages.
    if (mOut.size() < bytes) mOut.resize(std::max(bytes, 2 * mOut.size()));
}

void IndexedPngEncoder::append(const uint8_t* bytes, size_t count) {
    reserveOut(mPos + count + 8); // + 8: put() stores whole words past mPos
    std::memcpy(mOut.data() + mPos, bytes, count);
    mPos += count;
}

void IndexedPngEncoder::appendBe32(uint32_t v) {
    const uint8_t b[4] = {uint8_t(v >> 24), uint8_t(v >> 16), uint8_t(v >> 8), uint8_t(v)};
    append(b, 4);
}

inline void IndexedPngEncoder::put(uint64_t bits, int count) {
    // Branch-free: store all 8 bytes of the buffer, keep the < 8 bits of the last partial
    // byte (count ≤ 56; the row reserve leaves room for the overhanging bytes).
    mBits |= bits << mBitCount;
    mBitCount += count;
    std::memcpy(mOut.data() + mPos, &mBits, 8);
    const int bytes = mBitCount >> 3;
    mPos += size_t(bytes);
    mBits >>= 8 * bytes; // bytes ≤ 5: a defined shift
    mBitCount &= 7;
}

void IndexedPngEncoder::writeBlock(bool final) {
    const DeflateTables& t = gTables;
    std::vector<uint64_t> litFreq(mLitFreq.begin(), mLitFreq.end());
    std::vector<uint64_t> distFreq(mDistFreq.begin(), mDistFreq.begin() + 30);
    litFreq[256] = 1; // end of block
    // At least two codes per alphabet, so every code is complete (some decoders insist).
    if (std::count_if(distFreq.begin(), distFreq.end(), [](uint64_t f) { return f; }) < 2)
        distFreq[0] |= 1, distFreq[1] |= 1;
    if (std::count_if(litFreq.begin(), litFreq.end(), [](uint64_t f) { return f; }) < 2)
        litFreq[0] |= 1;
    const std::vector<uint8_t> litLen = huffmanLengths(litFreq, 15);
    const std::vector<uint8_t> distLen = huffmanLengths(distFreq, 15);
    const std::vector<uint32_t> litCode = canonicalCodes(litLen),
                                distCode = canonicalCodes(distLen);
    int hlit = 286, hdist = 30;
    while (hlit > 257 && !litLen[size_t(hlit - 1)])
        --hlit;
    while (hdist > 1 && !distLen[size_t(hdist - 1)])
        --hdist;

    // The code lengths, run-length coded: 17 (3..10 zeros), 18 (11..138 zeros), else 0..15.
    std::vector<uint8_t> all(litLen.begin(), litLen.begin() + hlit);
    all.insert(all.end(), distLen.begin(), distLen.begin() + hdist);
    std::vector<std::pair<uint8_t, uint8_t>> cl; // symbol, extra value
    for (size_t i = 0; i < all.size();) {
        size_t z = i;
        while (z < all.size() && all[z] == 0 && z - i < 138)
            ++z;
        const size_t zeros = z - i;
        if (zeros >= 11) {
            cl.push_back({18, uint8_t(zeros - 11)});
            i = z;
        } else if (zeros >= 3) {
            cl.push_back({17, uint8_t(zeros - 3)});
            i = z;
        } else {
            cl.push_back({all[i], 0});
            ++i;
        }
    }
    std::vector<uint64_t> clFreq(19, 0);
    for (const auto& c : cl)
        ++clFreq[c.first];
    if (std::count_if(clFreq.begin(), clFreq.end(), [](uint64_t f) { return f; }) < 2)
        clFreq[0] |= 1, clFreq[1] |= 1;
    const std::vector<uint8_t> clLen = huffmanLengths(clFreq, 7);
    const std::vector<uint32_t> clCode = canonicalCodes(clLen);
    static const int kClOrder[19] = {16, 17, 18, 0, 8,  7, 9,  6, 10, 5,
                                     11, 4,  12, 3, 13, 2, 14, 1, 15};
    int hclen = 19;
    while (hclen > 4 && !clLen[size_t(kClOrder[hclen - 1])])
        --hclen;

    // Room: the header (< 400 bytes) and ≤ 48 bits per token.
    reserveOut(mPos + 6 * mTokenCount + 512);
    put(final ? 1 : 0, 1);
    put(2, 2); // BTYPE = 10: dynamic Huffman codes
    put(uint64_t(hlit - 257), 5);
    put(uint64_t(hdist - 1), 5);
    put(uint64_t(hclen - 4), 4);
    for (int i = 0; i < hclen; ++i)
        put(clLen[size_t(kClOrder[i])], 3);
    for (const auto& c : cl) {
        put(clCode[c.first], clLen[c.first]);
        if (c.first == 17) put(c.second, 3);
        if (c.first == 18) put(c.second, 7);
    }

    // Per symbol: its code (bits 0..15), the code's length (16..23) and the length with the
    // extra bits (24..31). The literals' empty distance symbol writes nothing.
    uint32_t litEntry[286], distEntry[31];
    for (int s = 0; s < 286; ++s)
        litEntry[s] = litCode[size_t(s)] | uint32_t(litLen[size_t(s)]) << 16 |
                      uint32_t(litLen[size_t(s)] + t.lengthExtraBits[s]) << 24;
    for (int s = 0; s < 30; ++s)
        distEntry[s] = distCode[size_t(s)] | uint32_t(distLen[size_t(s)]) << 16 |
                       uint32_t(distLen[size_t(s)] + t.distanceExtraBits[s]) << 24;
    distEntry[kNoDistance] = 0;
    // The bit writer of put(), in locals: the stores into mOut may alias any member.
    uint8_t* out = mOut.data() + mPos;
    uint64_t buffer = mBits;
    int count = mBitCount;
    for (size_t i = 0; i < mTokenCount; ++i) {
        const uint32_t k = mTokens[i];
        const uint32_t l = litEntry[k & 0x1ff], d = distEntry[(k >> kDistanceShift) & 0x1f];
        uint64_t bits = (l & 0xffff) | uint64_t((k >> kLengthExtraShift) & 0x1f)
                                           << ((l >> 16) & 0xff);
        const int n = int(l >> 24);
        bits |= (uint64_t(d & 0xffff) | uint64_t(k >> kDistanceExtraShift) << ((d >> 16) & 0xff))
                << n;
        buffer |= bits << count;
        count += n + int(d >> 24);
        std::memcpy(out, &buffer, 8);
        out += count >> 3;
        buffer >>= 8 * (count >> 3);
        count &= 7;
    }
    mPos = size_t(out - mOut.data());
    mBits = buffer;
    mBitCount = count;
    put(litCode[256], litLen[256]);
    mTokenCount = 0;
    mLitFreq.fill(0);
    mDistFreq.fill(0);
}

inline void IndexedPngEncoder::adlerRun(uint8_t m, uint64_t k) {
    // k pixels p_0..p_3 appended to (A, B): A += k S; B += 4k A + Σ_c p_c k (2k + 2 − c),
    // i.e. B += 4k A + k ((2k + 2) S − Σ_c c p_c): polynomial in k, so k may be reduced first.
    // Short runs add without reducing; A < 2^22 and B < 2^44 until the next reduction at most
    // 2048 pixels later, far from overflowing 64 bits.
    const uint64_t S = mSum[m], T = mWeight[m];
    if (k < 256) {
        const uint64_t a0 = mA;
        mA += k * S;
        mB += 4 * k * a0 + k * ((2 * k + 2) * S - T);
        mPending += k;
        if (mPending >= 2048) {
            mA %= kAdlerMod;
            mB %= kAdlerMod;
            mPending = 0;
        }
        return;
    }
    const uint64_t kk = k % kAdlerMod;
    const uint64_t a0 = mA % kAdlerMod;
    mA = (a0 + kk * S) % kAdlerMod;
    const uint64_t inner = ((2 * kk + 2) * S - T) % kAdlerMod;
    mB = (mB % kAdlerMod + 4 * kk * a0 + kk * inner) % kAdlerMod;
    mPending = 0;
}

void IndexedPngEncoder::sumPixels(const uint8_t* row, int begin, int end) {
    // Per pixel, B += 4A + U and A += S (S = Σ bytes, U = 4S − Σ c·byte_c); four at a time,
    // B += 16A + 4(3S_0 + 2S_1 + S_2) + ΣU and A += ΣS, with S and U packed in one word (S in
    // the low half: its sums never carry into U's). Reduced every 4096 pixels: A < 2^23 and
    // B < 2^45 on the way. One predictable loop over all the noise between two long runs.
    uint64_t* const lane0 = mLaneCounts[0].data();
    uint64_t* const lane1 = mLaneCounts[1].data();
    uint64_t* const lane2 = mLaneCounts[2].data();
    uint64_t* const lane3 = mLaneCounts[3].data();
    const uint64_t* const terms = mAdlerTerms.data();
    for (int x = begin; x < end;) {
        const int stop = std::min(end, x + 4096);
        uint64_t a = mA, b = mB;
        for (; x + 4 <= stop; x += 4) {
            const uint8_t m0 = row[x], m1 = row[x + 1], m2 = row[x + 2], m3 = row[x + 3];
            ++lane0[m0];
            ++lane1[m1];
            ++lane2[m2];
            ++lane3[m3];
            const uint64_t t1 = terms[m0], t2 = t1 + terms[m1], t3 = t2 + terms[m2];
            const uint64_t t4 = t3 + terms[m3];
            b += 16 * a + 4 * uint64_t(uint32_t(t1 + t2 + t3)) + (t4 >> 32);
            a += uint32_t(t4);
        }
        for (; x < stop; ++x) {
            const uint8_t m = row[x];
            ++lane0[m];
            b += 4 * a + (terms[m] >> 32);
            a += uint32_t(terms[m]);
        }
        mA = a % kAdlerMod;
        mB = b % kAdlerMod;
        mPending = 0;
    }
}

void IndexedPngEncoder::addRow(const uint8_t* index) {
    if (mRows >= mHeight) throw Error("png: more rows than the image height");
    if (mTokenCount >= kBlockTokens) writeBlock(false); // bounded memory, adaptive codes
    const int width = mWidth;
    const int shift = mRowShift;
    const uint32_t columnMask = (uint32_t(1) << shift) - 1, slotMask = uint32_t(mRingRows - 1);
    const uint32_t slot = uint32_t(mRows) & slotMask; // this row's in the ring
    const uint32_t rowStart = slot << shift;
    const int64_t stride = mStride;
    uint8_t* const ring = mRing;
    uint8_t* const row = ring + rowStart;
    std::memcpy(row, index, size_t(width));
    // Words read past the row end (keys, run and match scans, which cut what they find to the
    // row) read zeros, not what an earlier row or image left there: equal input, equal bytes.
    std::memset(row + width, 0, kRowPadding);
    ++mRows;
    uint32_t* const longPatterns = mPatterns;
    uint32_t* const shortPatterns = mPatterns ? mPatterns + (size_t(1) << kLongBits) : nullptr;
    TokenSink out{mTokens.data() + mTokenCount, mLitFreq.data(), mDistFreq.data()};
    out.literal(0); // filter type 0
    mB += mA;
    int64_t offset = mOffset + 1; // of pixel x in the stream

    // A run's first pixel: a 4-byte match to the last pixel of its colour, or 4 literals.
    auto firstPixel = [&](uint8_t m) {
        const int64_t distance = offset - mLast[m];
        if (distance <= kWindow) {
            out.match(4, uint32_t(distance));
        } else {
            const uint32_t c = mRgba[m];
            out.literal(uint8_t(c));
            out.literal(uint8_t(c >> 8));
            out.literal(uint8_t(c >> 16));
            out.literal(uint8_t(c >> 24));
        }
    };
    int pending = 0; // pixels [pending, x) are not yet in the Adler-32 sums and counts
    for (int x = 0; x < width;) {
        const uint64_t indices = load64(row + x);
        const uint8_t m = uint8_t(indices);
        const uint64_t same = 0x0101010101010101ull * m;
        if (x + kLongRun <= width && indices == same && load64(row + x + 8) == same) {
            // A run of at least kLongRun pixels.
            const int e = runEnd(row, x, width, m);
            const int k = e - x;
            sumPixels(row, pending, x);
            pending = e;
            firstPixel(m);
            out.run(4 * uint64_t(k - 1));
            mLaneCounts[0][m] += uint64_t(k);
            adlerRun(m, uint64_t(k));
            offset += 4 * int64_t(k);
            mLast[m] = offset - 4;
            x = e;
            continue;
        }
        if (longPatterns && x + kShortPattern <= width) {
            // The last token start with the same hash: a match if its indices agree and it lies
            // within the window, behind x. Near the row end the long key reads padding; what
            // is found with it is cut to the row below.
            const uint32_t here = rowStart + uint32_t(x);
            int64_t distance = 0;
            const uint8_t* source = nullptr;
            auto lookup = [&](uint32_t& entry, uint64_t key, uint64_t mask) {
                const uint32_t there = entry;
                entry = here;
                const uint32_t rowsBack = (slot - (there >> shift)) & slotMask;
                distance = int64_t(rowsBack) * stride + 4 * (int64_t(x) - (there & columnMask));
                source = ring + there;
                return uint64_t(distance - 1) < uint64_t(kWindow) && (load64(source) & mask) == key;
            };
            const uint64_t shortKey = indices & 0xffffffffull;
            uint32_t& shortEntry = shortPatterns[patternHash<kShortBits>(shortKey)];
            bool found = lookup(longPatterns[patternHash<kLongBits>(indices)], indices, ~0ull);
            if (found)
                shortEntry = here;
            else
                found = lookup(shortEntry, shortKey, 0xffffffffull);
            if (found) {
                // Extend while the indices agree, within both rows (a match must not take the
                // filter byte of the source's next row).
                const int sourceX = int(uint32_t(source - ring) & columnMask);
                const int limit = std::min(width - x, width - sourceX);
                int n = kShortPattern;
                while (n < limit) {
                    const uint64_t next = load64(row + x + n);
                    const uint64_t diff = next ^ load64(source + n);
                    if (diff) {
                        n += __builtin_ctzll(diff) / 8;
                        break;
                    }
                    // 8 equal indices: perhaps a long run, which costs O(1) in the run path
                    // but O(pixels) in a match (Adler-32 and counts are summed per pixel).
                    if (next == 0x0101010101010101ull * uint8_t(next)) break;
                    n += 8;
                }
                n = std::min(n, limit);
                for (int left = n; left > 0; left -= kMatchPixels)
                    out.match(4 * uint32_t(std::min(left, kMatchPixels)), uint32_t(distance));
                offset += 4 * int64_t(n);
                mLast[row[x + n - 1]] = offset - 4;
                x += n;
                continue;
            }
        }
        // No pattern: the run (< kLongRun pixels) as its first pixel and a match at distance 4.
        const int e = runEnd(row, x, width, m);
        const int k = e - x;
        firstPixel(m);
        out.run(4 * uint64_t(k - 1));
        offset += 4 * int64_t(k);
        mLast[m] = offset - 4;
        x = e;
    }
    sumPixels(row, pending, width);
    mOffset = offset;
    mTokenCount = size_t(out.next - mTokens.data());
}

const std::array<uint64_t, 256>& IndexedPngEncoder::counts() const {
    for (size_t i = 0; i < 256; ++i)
        mCounts[i] = mLaneCounts[0][i] + mLaneCounts[1][i] + mLaneCounts[2][i] + mLaneCounts[3][i];
    return mCounts;
}

std::vector<uint8_t> IndexedPngEncoder::finish() {
    if (mRows != mHeight) throw Error("png: fewer rows than the image height");
    writeBlock(true);
    while (mBitCount > 0) { // the last partial byte
        const uint8_t last = uint8_t(mBits);
        append(&last, 1);
        mBits >>= 8;
        mBitCount -= 8;
    }
    mBitCount = 0;
    mA %= kAdlerMod;
    mB %= kAdlerMod;
    appendBe32(uint32_t((mB << 16) | mA));
    const size_t dataStart = kIdatStart + 8;
    const uint32_t length = uint32_t(mPos - dataStart);
    for (int i = 0; i < 4; ++i)
        mOut[kIdatStart + size_t(i)] = uint8_t(length >> (24 - 8 * i));
    appendBe32(crc32(mOut.data() + kIdatStart + 4, mPos - kIdatStart - 4));
    static const uint8_t kEnd[12] = {0, 0, 0, 0, 'I', 'E', 'N', 'D', 0xae, 0x42, 0x60, 0x82};
    append(kEnd, 12);
    return std::vector<uint8_t>(mOut.begin(), mOut.begin() + long(mPos));
}

} // namespace detail
} // namespace metamer
