#include "Png.h"

#include <metamer/core/Error.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>

namespace metamer {
namespace detail {

namespace {

// The bit writer and the run scanner read and write words little-endian.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "little-endian byte order assumed");

constexpr uint64_t kAdlerMod = 65521;
constexpr int64_t kWindow = 32768;  // deflate's largest match distance

/// A Huffman code as deflate writes it: bit-reversed, since the bit stream is LSB-first but
/// codes are defined MSB-first (RFC 1951 §3.1.1).
uint32_t reversed(uint32_t code, int length) {
    uint32_t r = 0;
    for (int i = 0; i < length; ++i) r |= ((code >> i) & 1u) << (length - 1 - i);
    return r;
}

/// Symbol and extra bits of every match length (3..258) and distance (1..32768), RFC 1951
/// §3.2.5.
struct DeflateTables {
    uint16_t lengthSymbol[259] = {};
    uint8_t lengthExtraBits[259] = {};
    uint16_t lengthExtra[259] = {};
    uint8_t distanceSymbol[kWindow + 1] = {};
    uint8_t distanceExtraBits[kWindow + 1] = {};
    uint16_t distanceExtra[kWindow + 1] = {};
    DeflateTables() {
        static const int lengthBase[29] = {3,  4,  5,  6,  7,  8,  9,  10, 11,  13,
                                           15, 17, 19, 23, 27, 31, 35, 43, 51,  59,
                                           67, 83, 99, 115, 131, 163, 195, 227, 258};
        static const int lengthExtraCount[29] = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2,
                                                 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
        for (int c = 0; c < 29; ++c) {
            const int end = c == 28 ? 259 : lengthBase[c + 1];
            for (int len = lengthBase[c]; len < end && len <= 258; ++len) {
                lengthSymbol[len] = uint16_t(257 + c);
                lengthExtraBits[len] = uint8_t(lengthExtraCount[c]);
                lengthExtra[len] = uint16_t(len - lengthBase[c]);
            }
        }
        for (int c = 0; c < 30; ++c) {
            const int extra = c < 4 ? 0 : c / 2 - 1;
            const int base = c < 4 ? c + 1 : (1 << (extra + 1)) + 1 + (c & 1) * (1 << extra);
            for (int d = base; d < base + (1 << extra) && d <= kWindow; ++d) {
                distanceSymbol[d] = uint8_t(c);
                distanceExtraBits[d] = uint8_t(extra);
                distanceExtra[d] = uint16_t(d - base);
            }
        }
    }
};

const DeflateTables gTables;  // built at load time: no guard on the per-token path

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
                for (int p = parent[size_t(i)]; p >= 0; p = parent[size_t(p)]) ++d;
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
    for (uint8_t l : lengths) ++count[l];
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

/// CRC-32 of PNG chunks (ISO 3309, as zlib's crc32), slicing by 8.
struct CrcTable {
    uint32_t t[8][256];
    CrcTable() {
        for (uint32_t i = 0; i < 256; ++i) {
            uint32_t c = i;
            for (int k = 0; k < 8; ++k) c = c & 1 ? 0xedb88320u ^ (c >> 1) : c >> 1;
            t[0][i] = c;
        }
        for (int s = 1; s < 8; ++s)
            for (int i = 0; i < 256; ++i) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xff];
    }
};

uint32_t crc32(const uint8_t* p, size_t n) {
    static const CrcTable table;
    const auto& t = table.t;
    uint32_t c = 0xffffffffu;
    for (; n >= 8; n -= 8, p += 8) {
        uint32_t lo, hi;
        std::memcpy(&lo, p, 4);
        std::memcpy(&hi, p + 4, 4);
        lo ^= c;
        c = t[7][lo & 0xff] ^ t[6][(lo >> 8) & 0xff] ^ t[5][(lo >> 16) & 0xff] ^ t[4][lo >> 24] ^
            t[3][hi & 0xff] ^ t[2][(hi >> 8) & 0xff] ^ t[1][(hi >> 16) & 0xff] ^ t[0][hi >> 24];
    }
    for (; n; --n, ++p) c = t[0][(c ^ *p) & 0xff] ^ (c >> 8);
    return c ^ 0xffffffffu;
}

/// End of the run of index m that starts at x (8 indices per step).
int runEnd(const uint8_t* index, int x, int width, uint8_t m) {
    const uint64_t pattern = 0x0101010101010101ull * m;
    int i = x + 1;
    for (; i + 8 <= width; i += 8) {
        uint64_t v;
        std::memcpy(&v, index + i, 8);
        v ^= pattern;  // little-endian: the lowest set byte is the first differing index
        if (v) return i + __builtin_ctzll(v) / 8;
    }
    while (i < width && index[i] == m) ++i;
    return i;
}

constexpr size_t kIdatStart = 8 + 25;  // signature + IHDR chunk

} // namespace

IndexedPngEncoder::IndexedPngEncoder(int width, int height, const std::vector<uint32_t>& table,
                                     Scratch* scratch)
    : mWidth(width), mHeight(height), mTokens(scratch ? scratch->tokens : mOwn.tokens),
      mOut(scratch ? scratch->out : mOwn.out) {
    for (size_t i = 0; i < table.size() && i < 256; ++i) mRgba[i] = table[i];
    for (int i = 0; i < 256; ++i) {
        const uint32_t c = mRgba[size_t(i)];
        const uint32_t p[4] = {c & 0xff, (c >> 8) & 0xff, (c >> 16) & 0xff, c >> 24};
        mSum[size_t(i)] = p[0] + p[1] + p[2] + p[3];
        mWeight[size_t(i)] = p[1] + 2 * p[2] + 3 * p[3];
    }
    mLast.fill(std::numeric_limits<int64_t>::min() / 2);
    static const uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    mTokens.clear();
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
    appendBe32(0);  // IDAT length, set by finish()
    const uint8_t idat[6] = {'I', 'D', 'A', 'T', 0x78, 0x01};  // + zlib header: 32K, fastest
    append(idat, 6);
    mTokens.reserve(kBlockTokens + 5 * size_t(width) + 8);
}

void IndexedPngEncoder::reserveOut(size_t bytes) {
    // Grows geometrically and never shrinks: a borrowed buffer keeps its (touched) pages.
    if (mOut.size() < bytes) mOut.resize(std::max(bytes, 2 * mOut.size()));
}

void IndexedPngEncoder::append(const uint8_t* bytes, size_t count) {
    reserveOut(mPos + count + 8);  // + 8: put() stores whole words past mPos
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
    mBits >>= 8 * bytes;  // bytes ≤ 5: a defined shift
    mBitCount &= 7;
}

inline void IndexedPngEncoder::literalPixel(uint8_t m) {
    const uint32_t c = mRgba[m];
    mTokens.push_back(c & 0xff);
    mTokens.push_back((c >> 8) & 0xff);
    mTokens.push_back((c >> 16) & 0xff);
    mTokens.push_back(c >> 24);
}

/// A match token: bit 31 set, length (3..258) in bits 16..24, distance − 1 in bits 0..14.
inline uint32_t matchToken(uint32_t length, uint32_t distance) {
    return 0x80000000u | (length << 16) | (distance - 1);
}

inline void IndexedPngEncoder::pixelMatch(uint32_t distance) {
    mTokens.push_back(matchToken(4, distance));
}

inline void IndexedPngEncoder::runMatch(uint64_t length) {
    while (length > 0) {
        uint64_t c = std::min<uint64_t>(length, 258);
        if (length - c == 1 || length - c == 2) c = length - 3;  // a match is ≥ 3 bytes
        mTokens.push_back(matchToken(uint32_t(c), 4));
        length -= c;
    }
}

void IndexedPngEncoder::writeBlock(bool final) {
    const DeflateTables& t = gTables;
    std::vector<uint64_t> litFreq(286, 0), distFreq(30, 0);
    for (uint32_t k : mTokens) {
        if (k & 0x80000000u) {
            ++litFreq[t.lengthSymbol[(k >> 16) & 0x1ff]];
            ++distFreq[t.distanceSymbol[(k & 0x7fff) + 1]];
        } else {
            ++litFreq[k];
        }
    }
    litFreq[256] = 1;  // end of block
    // At least two codes per alphabet, so every code is complete (some decoders insist).
    if (std::count_if(distFreq.begin(), distFreq.end(), [](uint64_t f) { return f; }) < 2)
        distFreq[0] |= 1, distFreq[1] |= 1;
    if (std::count_if(litFreq.begin(), litFreq.end(), [](uint64_t f) { return f; }) < 2)
        litFreq[0] |= 1;
    const std::vector<uint8_t> litLen = huffmanLengths(litFreq, 15);
    const std::vector<uint8_t> distLen = huffmanLengths(distFreq, 15);
    const std::vector<uint32_t> litCode = canonicalCodes(litLen), distCode = canonicalCodes(distLen);
    int hlit = 286, hdist = 30;
    while (hlit > 257 && !litLen[size_t(hlit - 1)]) --hlit;
    while (hdist > 1 && !distLen[size_t(hdist - 1)]) --hdist;

    // The code lengths, run-length coded: 17 (3..10 zeros), 18 (11..138 zeros), else 0..15.
    std::vector<uint8_t> all(litLen.begin(), litLen.begin() + hlit);
    all.insert(all.end(), distLen.begin(), distLen.begin() + hdist);
    std::vector<std::pair<uint8_t, uint8_t>> cl;  // symbol, extra value
    for (size_t i = 0; i < all.size();) {
        size_t z = i;
        while (z < all.size() && all[z] == 0 && z - i < 138) ++z;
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
    for (const auto& c : cl) ++clFreq[c.first];
    if (std::count_if(clFreq.begin(), clFreq.end(), [](uint64_t f) { return f; }) < 2)
        clFreq[0] |= 1, clFreq[1] |= 1;
    const std::vector<uint8_t> clLen = huffmanLengths(clFreq, 7);
    const std::vector<uint32_t> clCode = canonicalCodes(clLen);
    static const int kClOrder[19] = {16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15};
    int hclen = 19;
    while (hclen > 4 && !clLen[size_t(kClOrder[hclen - 1])]) --hclen;

    // Room: the header (< 400 bytes) and ≤ 48 bits per token.
    reserveOut(mPos + 6 * mTokens.size() + 512);
    put(final ? 1 : 0, 1);
    put(2, 2);  // BTYPE = 10: dynamic Huffman codes
    put(uint64_t(hlit - 257), 5);
    put(uint64_t(hdist - 1), 5);
    put(uint64_t(hclen - 4), 4);
    for (int i = 0; i < hclen; ++i) put(clLen[size_t(kClOrder[i])], 3);
    for (const auto& c : cl) {
        put(clCode[c.first], clLen[c.first]);
        if (c.first == 17) put(c.second, 3);
        if (c.first == 18) put(c.second, 7);
    }
    for (uint32_t k : mTokens) {
        if (k & 0x80000000u) {
            const uint32_t len = (k >> 16) & 0x1ff, dist = (k & 0x7fff) + 1;
            const uint16_t ls = t.lengthSymbol[len];
            const uint8_t ds = t.distanceSymbol[dist];
            uint64_t bits = litCode[ls];
            int n = litLen[ls];
            bits |= uint64_t(t.lengthExtra[len]) << n;
            n += t.lengthExtraBits[len];
            bits |= uint64_t(distCode[ds]) << n;
            n += distLen[ds];
            bits |= uint64_t(t.distanceExtra[dist]) << n;
            n += t.distanceExtraBits[dist];
            put(bits, n);
        } else {
            put(litCode[k], litLen[k]);
        }
    }
    put(litCode[256], litLen[256]);
    mTokens.clear();
}

inline void IndexedPngEncoder::adlerRun(uint8_t m, uint64_t k) {
    // k pixels p_0..p_3 appended to (A, B): A += k S; B += 4k A + Σ_c p_c k (2k + 2 − c),
    // i.e. B += 4k A + k ((2k + 2) S − Σ_c c p_c): polynomial in k, so k may be reduced first.
    // Short runs (halftone noise) add without reducing; A < 2^22 and B < 2^44 until the next
    // reduction at most 2048 pixels later, far from overflowing 64 bits.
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

void IndexedPngEncoder::addRow(const uint8_t* index) {
    if (mRows >= mHeight) throw Error("png: more rows than the image height");
    ++mRows;
    if (mTokens.size() >= kBlockTokens) writeBlock(false);  // bounded memory, adaptive codes
    mTokens.push_back(0);  // filter type 0
    mB += mA;
    mOffset += 1;
    for (int x = 0; x < mWidth;) {
        const uint8_t m = index[x];
        const int e = runEnd(index, x, mWidth, m);
        const uint64_t k = uint64_t(e - x);
        mCounts[m] += k;
        const int64_t distance = mOffset - mLast[m];
        if (distance <= kWindow) pixelMatch(uint32_t(distance));
        else literalPixel(m);
        if (k > 1) runMatch(4 * (k - 1));
        mLast[m] = mOffset + int64_t(4 * (k - 1));
        adlerRun(m, k);
        mOffset += int64_t(4 * k);
        x = e;
    }
}

std::vector<uint8_t> IndexedPngEncoder::finish() {
    if (mRows != mHeight) throw Error("png: fewer rows than the image height");
    writeBlock(true);
    while (mBitCount > 0) {  // the last partial byte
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
    for (int i = 0; i < 4; ++i) mOut[kIdatStart + size_t(i)] = uint8_t(length >> (24 - 8 * i));
    appendBe32(crc32(mOut.data() + kIdatStart + 4, mPos - kIdatStart - 4));
    static const uint8_t kEnd[12] = {0, 0, 0, 0, 'I', 'E', 'N', 'D', 0xae, 0x42, 0x60, 0x82};
    append(kEnd, 12);
    return std::vector<uint8_t>(mOut.begin(), mOut.begin() + long(mPos));
}

void writeFileBytes(const std::string& path, const std::vector<uint8_t>& bytes,
                    const std::string& what) {
    FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) throw Error(what + ": cannot write " + path);
    const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
    if (std::fclose(f) != 0 || !ok) throw Error(what + ": cannot write " + path);
}

void writeRgbaPng(const std::string& path, int width, int height, const uint8_t* rgba,
                  int compressionLevel, const std::string& what) {
    OIIO::ImageSpec spec(width, height, 4, OIIO::TypeDesc::UINT8);
    // Unassociated: OIIO's PNG writer would otherwise "un-premultiply" RGB by A and change the
    // material colours of translucent display RGBA.
    spec.attribute("oiio:UnassociatedAlpha", 1);
    spec.attribute("png:compressionLevel", compressionLevel);
    // No row filter (PNG_FILTER_NONE): material images are index-like, so the Sub/Up/Paeth
    // predictors only add noise; libpng's adaptive choice triples the encoding time and gives
    // larger files here (measured: 45 → 14.5 ns of CPU per pixel at zlib level 1).
    spec.attribute("png:filter", 8);
    auto out = OIIO::ImageOutput::create(path);
    if (!out || !out->open(path, spec))
        throw Error(what + ": cannot write " + path + ": " +
                    (out ? out->geterror() : OIIO::geterror()));
    if (!out->write_image(OIIO::TypeDesc::UINT8, rgba) || !out->close())
        throw Error(what + ": cannot write " + path + ": " + out->geterror());
}

PngHeader readPngHeader(const std::string& path, const std::string& what) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw InputError(what + ": " + path + " is missing");
    unsigned char b[29] = {};
    f.read(reinterpret_cast<char*>(b), sizeof b);
    static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (f.gcount() != sizeof b || std::char_traits<char>::compare(
                                      reinterpret_cast<const char*>(b),
                                      reinterpret_cast<const char*>(kSignature), 8) != 0 ||
        std::char_traits<char>::compare(reinterpret_cast<const char*>(b + 12), "IHDR", 4) != 0)
        throw InputError(what + ": " + path + " is not a PNG file");
    auto be32 = [&](int o) {
        return int((uint32_t(b[o]) << 24) | (uint32_t(b[o + 1]) << 16) |
                   (uint32_t(b[o + 2]) << 8) | uint32_t(b[o + 3]));
    };
    PngHeader h;
    h.width = be32(16);
    h.height = be32(20);
    h.bitDepth = b[24];
    h.colorType = b[25];
    return h;
}

void readRgbaPng(const std::string& path, int width, int height, uint8_t* rgba,
                 const std::string& what) {
    const PngHeader h = readPngHeader(path, what);
    if (h.width != width || h.height != height)
        throw InputError(what + ": " + path + " is " + std::to_string(h.width) + " x " +
                         std::to_string(h.height) + " pixels, expected " +
                         std::to_string(width) + " x " + std::to_string(height));
    if (h.bitDepth != 8 || h.colorType != 6)
        throw InputError(what + ": " + path + " is not an 8-bit RGBA PNG (bit depth " +
                         std::to_string(h.bitDepth) + ", colour type " +
                         std::to_string(h.colorType) +
                         "); material slices are 32-bit RGBA, never palette or RGB");
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = OIIO::ImageInput::open(path, &config);
    if (!in) throw InputError(what + ": cannot read " + path + ": " + OIIO::geterror());
    const bool ok = in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, rgba);
    const std::string error = ok ? std::string() : in->geterror();
    in->close();
    if (!ok) throw InputError(what + ": cannot read " + path + ": " + error);
}

} // namespace detail
} // namespace metamer
