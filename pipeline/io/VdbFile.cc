#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/io/SurfaceVolume.h>
#include <metamer/io/VdbFile.h>

#include <openvdb/io/Archive.h>
#include <openvdb/io/Compression.h>
#include <openvdb/io/DelayedLoadMetadata.h>

#include <sys/stat.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <tuple>
#include <vector>

namespace metamer {

namespace {

// The layout checked here is OpenVDB's file format, versions 222 to 224 (OpenVDB 3 to 11); it
// is summarised in docs/reliability.md; other versions are refused. Nothing here allocates by
// a size the file declares beyond what the file holds (a blosc chunk, a leaf's values), except
// per-leaf tables of the file's own leaf count (bounded by the file size / 64).

constexpr int64_t kMagic = 0x56444220;
constexpr uint32_t kVersionNodeMaskCompression = 222;
constexpr uint32_t kCompressZip = 0x1, kCompressActiveMask = 0x2, kCompressBlosc = 0x4;

struct Damaged {
    std::string what;
};

/// What a grid's "file_delayed_load" metadata declares (OpenVDB uses it to seek over leaves
/// that are loaded later; it trusts it to index its tables and to skip bytes).
struct DelayedLoad {
    bool present = false;
    uint32_t leaves = 0;
    bool hasSizes = false;
    std::string raw; // the entry's size and value, as Metadata::read reads them
};

using LeafMask = std::array<uint64_t, 8>;

/// One leaf's value chunk as the file holds it.
struct LeafChunk {
    int8_t flag = 0;
    uint64_t bytes = 0; // from the chunk's size field to its end
};

/// Bounds-checked little reader over the file (std::ifstream, so GB files are not loaded).
class Scan {
public:
    Scan(std::ifstream& in, uint64_t size) : mIn(in), mSize(size) {}

    uint64_t pos() const { return mPos; }
    uint64_t size() const { return mSize; }
    uint64_t left() const { return mSize - mPos; }

    void need(uint64_t bytes, const std::string& what) const {
        if (bytes > left())
            throw Damaged{what + " needs " + std::to_string(bytes) + " bytes at offset " +
                          std::to_string(mPos) + ", but the file has " + std::to_string(left()) +
                          " left"};
    }
    void read(void* dst, uint64_t bytes, const std::string& what) {
        need(bytes, what);
        mIn.seekg(std::streamoff(mPos));
        mIn.read(static_cast<char*>(dst), std::streamsize(bytes));
        if (!mIn) throw Damaged{"cannot read " + what + " at offset " + std::to_string(mPos)};
        mPos += bytes;
    }
    void skip(uint64_t bytes, const std::string& what) {
        need(bytes, what);
        mPos += bytes;
    }
    void seek(uint64_t to, const std::string& what) {
        if (to > mSize)
            throw Damaged{what + " points to offset " + std::to_string(to) + ", past the end (" +
                          std::to_string(mSize) + " bytes)"};
        mPos = to;
    }
    template <typename T> T get(const std::string& what) {
        T v;
        read(&v, sizeof v, what);
        return v;
    }
    /// OpenVDB's string: uint32 length, then the bytes. Returns at most keep bytes of it.
    std::string string(const std::string& what, size_t keep = 256) {
        const uint32_t n = get<uint32_t>(what + " length");
        need(n, what + " (declared " + std::to_string(n) + " bytes)");
        std::string s(std::min<size_t>(n, keep), '\0');
        if (!s.empty()) read(s.data(), s.size(), what);
        mPos += n - s.size();
        return s;
    }

private:
    std::ifstream& mIn;
    uint64_t mSize;
    uint64_t mPos = 0;
};

size_t fixedMetadataSize(const std::string& type) {
    static const std::map<std::string, size_t> sizes{
        {"bool", 1},   {"int32", 4},  {"int64", 8},  {"float", 4},  {"double", 8}, {"vec2i", 8},
        {"vec2s", 8},  {"vec2d", 16}, {"vec3i", 12}, {"vec3s", 12}, {"vec3d", 24}, {"vec4i", 16},
        {"vec4s", 16}, {"vec4d", 32}, {"mat4s", 64}, {"mat4d", 128}};
    const auto it = sizes.find(type);
    return it == sizes.end() ? 0 : it->second;
}

// The blosc header's uncompressed size (bytes 4..7); the chunk must be at least its 16 bytes.
uint32_t bloscNbytes(Scan& s, uint32_t chunk, const std::string& what) {
    if (chunk < 16) throw Damaged{what + " is a " + std::to_string(chunk) + "-byte blosc chunk"};
    uint32_t header[4];
    s.read(header, sizeof header, what);
    s.skip(chunk - 16, what);
    return header[1];
}

// OpenVDB pads buffers shorter than 128 bytes (points::BLOSC_PAD_BYTES) before compressing.
bool bloscHolds(uint64_t nbytes, uint64_t expected) {
    return nbytes == expected || (expected < 128 && nbytes == 128);
}

// io::DelayedLoadMetadata::readValue: leaf count, mask table, compressed-size table, each
// raw or blosc-compressed; OpenVDB sizes its tables by the count and by the blosc headers.
void scanDelayedLoad(Scan& s, uint32_t bytes, const std::string& item, DelayedLoad* out) {
    const uint64_t start = s.pos();
    DelayedLoad d;
    d.present = true;
    if (bytes == 0) {
        if (out) *out = d;
        return;
    }
    d.leaves = s.get<uint32_t>(item + " leaf count");
    if (uint64_t(d.leaves) * 64 > s.size())
        throw Damaged{item + " declares " + std::to_string(d.leaves) +
                      " leaves, more than the file could hold"};
    const uint32_t maskChunk = s.get<uint32_t>(item + " mask size");
    if (maskChunk > 0) {
        if (const uint32_t n = bloscNbytes(s, maskChunk, item + " mask"); !bloscHolds(n, d.leaves))
            throw Damaged{item + "'s mask table holds " + std::to_string(n) + " bytes for " +
                          std::to_string(d.leaves) + " leaves"};
    } else {
        s.skip(d.leaves, item + " mask");
    }
    const uint32_t sizeChunk = s.get<uint32_t>(item + " size table size");
    if (sizeChunk != 0xffffffffu) {
        d.hasSizes = true;
        if (sizeChunk > 0) {
            if (const uint32_t n = bloscNbytes(s, sizeChunk, item + " size table");
                !bloscHolds(n, uint64_t(d.leaves) * 8))
                throw Damaged{item + "'s size table holds " + std::to_string(n) + " bytes for " +
                              std::to_string(d.leaves) + " leaves"};
        } else {
            s.skip(uint64_t(d.leaves) * 8, item + " size table");
        }
    }
    if (s.pos() - start > bytes)
        throw Damaged{item + " holds more than its declared " + std::to_string(bytes) + " bytes"};
    s.seek(start + bytes, item);
    if (out) {
        d.raw.resize(4 + size_t(bytes));
        std::memcpy(d.raw.data(), &bytes, 4);
        s.seek(start, item);
        s.read(d.raw.data() + 4, bytes, item);
        *out = std::move(d);
    }
}

void scanMetaMap(Scan& s, const std::string& where, DelayedLoad* delayed = nullptr) {
    const uint32_t count = s.get<uint32_t>(where + " metadata count");
    // Each entry holds at least two string lengths and a value size.
    if (uint64_t(count) * 12 > s.left())
        throw Damaged{where + " declares " + std::to_string(count) +
                      " metadata entries, more than its remaining " + std::to_string(s.left()) +
                      " bytes can hold"};
    for (uint32_t i = 0; i < count; ++i) {
        const std::string name = s.string(where + " metadata name");
        const std::string type = s.string(where + " metadata '" + excerpt(name, 40) + "' type");
        const std::string item = where + " metadata '" + excerpt(name, 40) + "'";
        const uint32_t bytes = s.get<uint32_t>(item + " size");
        s.need(bytes, item + " (declared " + std::to_string(bytes) + " bytes)");
        if (const size_t fixed = fixedMetadataSize(type); fixed && bytes != fixed)
            throw Damaged{item + " of type " + type + " declares " + std::to_string(bytes) +
                          " bytes, not " + std::to_string(fixed)};
        if (type == "__delayedload") {
            scanDelayedLoad(s, bytes, item, name == "file_delayed_load" ? delayed : nullptr);
        } else {
            s.skip(bytes, item);
        }
    }
}

/// Bytes of a transform's map after its type name, for the maps OpenVDB registers with a
/// fixed layout; 0 for others (the frustum map, custom maps).
size_t mapSize(const std::string& type) {
    if (type == "AffineMap" || type == "UnitaryMap") return 128;
    if (type == "ScaleMap" || type == "UniformScaleMap") return 5 * 24;
    if (type == "TranslationMap") return 24;
    if (type == "ScaleTranslateMap" || type == "UniformScaleTranslateMap") return 6 * 24;
    return 0;
}

struct TreeType {
    size_t valueSize = 0; // bytes per value in memory
    size_t halfSize = 0;  // bytes per value stored as half (the _HalfFloat suffix); 0: not real
    bool isBool = false, isMask = false;
};

bool treeType(std::string type, TreeType& t) {
    static const std::map<std::string, TreeType> types{{"Tree_bool_5_4_3", {1, 0, true, false}},
                                                       {"Tree_mask_5_4_3", {1, 0, false, true}},
                                                       {"Tree_int32_5_4_3", {4, 0}},
                                                       {"Tree_int64_5_4_3", {8, 0}},
                                                       {"Tree_float_5_4_3", {4, 2}},
                                                       {"Tree_double_5_4_3", {8, 2}},
                                                       {"Tree_vec3i_5_4_3", {12, 0}},
                                                       {"Tree_vec3s_5_4_3", {12, 6}},
                                                       {"Tree_vec3d_5_4_3", {24, 6}}};
    const auto it = types.find(type);
    if (it == types.end()) return false;
    t = it->second;
    return true;
}

/// A grid's tree, walked as OpenVDB reads it (RootNode, InternalNode<5>, InternalNode<4>,
/// LeafNode<3>: readTopology, then readBuffers in the root's key order).
class TreeScan {
public:
    TreeScan(Scan& s, const TreeType& t, bool half, uint32_t compression, std::string where,
             bool decompress)
        : mS(s), mT(t), mHalf(half && t.halfSize), mCompression(compression),
          mWhere(std::move(where)), mDecompress(decompress) {}

    void topology() {
        mS.get<int32_t>(mWhere + " buffer count");
        const size_t vs = mT.isMask ? 1 : mT.valueSize;
        mS.skip(vs, mWhere + " background");
        const uint32_t tiles = mS.get<uint32_t>(mWhere + " root tile count");
        const uint32_t children = mS.get<uint32_t>(mWhere + " root child count");
        if (uint64_t(tiles) * (13 + vs) > mS.left() ||
            uint64_t(children) * (12 + 2 * 4096) > mS.left())
            throw Damaged{mWhere + " declares " + std::to_string(tiles) + " root tiles and " +
                          std::to_string(children) + " root children, more than its remaining " +
                          std::to_string(mS.left()) + " bytes can hold"};
        mS.skip(uint64_t(tiles) * (13 + vs), mWhere + " root tiles");
        for (uint32_t c = 0; c < children; ++c) {
            int32_t origin[3];
            mS.read(origin, sizeof origin, mWhere + " root child origin");
            const auto key = std::make_tuple(origin[0], origin[1], origin[2]);
            // OpenVDB would replace (and leak) the earlier child of a repeated origin.
            if (mRootChildren.count(key))
                throw Damaged{mWhere + " has two root children at (" + std::to_string(origin[0]) +
                              ", " + std::to_string(origin[1]) + ", " + std::to_string(origin[2]) +
                              ")"};
            std::vector<LeafMask>& leaves = mRootChildren[key];
            internal(4096, 32768, 2, leaves);
        }
    }

    void buffers() {
        for (const auto& child : mRootChildren)
            for (const LeafMask& mask : child.second)
                leafBuffer(mask);
    }

    /// Leaves in buffer order, with the chunk each holds (bool and mask leaves: none).
    const std::vector<LeafChunk>& chunks() const { return mChunks; }
    uint64_t leafCount() const {
        uint64_t n = 0;
        for (const auto& child : mRootChildren)
            n += child.second.size();
        return n;
    }

private:
    // One internal node: child mask, value mask (maskBytes each), its values, its children.
    void internal(size_t maskBytes, uint32_t numValues, int level, std::vector<LeafMask>& leaves) {
        std::vector<uint64_t> childMask(maskBytes / 8), valueMask(maskBytes / 8);
        mS.read(childMask.data(), maskBytes, mWhere + " node child mask");
        mS.read(valueMask.data(), maskBytes, mWhere + " node value mask");
        compressedValues(numValues, popcount(valueMask), maskBytes);
        const uint64_t kids = popcount(childMask);
        if (level == 2) {
            if (kids * (2 * 512) > mS.left())
                throw Damaged{mWhere + " node declares " + std::to_string(kids) +
                              " children, more than the file can hold"};
            for (uint64_t k = 0; k < kids; ++k)
                internal(512, 4096, 1, leaves);
        } else {
            if (kids * 64 > mS.left())
                throw Damaged{mWhere + " node declares " + std::to_string(kids) +
                              " leaves, more than the file can hold"};
            for (uint64_t k = 0; k < kids; ++k) {
                LeafMask mask;
                mS.read(mask.data(), sizeof(uint64_t) * 8, mWhere + " leaf mask");
                leaves.push_back(mask);
            }
        }
    }

    void leafBuffer(const LeafMask& topologyMask) {
        if (mT.isBool) {
            mS.skip(64 + 12 + 64, mWhere + " bool leaf");
            return;
        }
        if (mT.isMask) {
            mS.skip(64 + 12, mWhere + " mask leaf");
            return;
        }
        // OpenVDB reads a loaded leaf by the topology's mask and a delay-loaded one by this
        // copy; they must agree, or the value count differs between the two.
        LeafMask mask;
        mS.read(mask.data(), sizeof(uint64_t) * 8, mWhere + " leaf value mask");
        if (mask != topologyMask)
            throw Damaged{mWhere + " leaf value mask at offset " + std::to_string(mS.pos() - 64) +
                          " differs from the tree's"};
        mLeaf = true;
        compressedValues(512, popcount(mask.data(), 8), 64);
        mLeaf = false;
    }

    // io::readCompressedValues: flag byte, inactive values, selection mask, then the data.
    void compressedValues(uint32_t count, uint64_t active, size_t maskBytes) {
        const size_t vs = mT.isBool || mT.isMask ? 1 : mT.valueSize;
        LeafChunk chunkInfo;
        const int8_t flag = mS.get<int8_t>(mWhere + " value compression flag");
        chunkInfo.flag = flag;
        if (flag == 2 || flag == 4 || flag == 5) mS.skip(vs, mWhere + " inactive value");
        if (flag == 5) mS.skip(vs, mWhere + " inactive value");
        if (flag == 3 || flag == 4 || flag == 5) mS.skip(maskBytes, mWhere + " selection mask");
        const bool maskCompressed = mCompression & kCompressActiveMask;
        const uint64_t n = maskCompressed && flag != 6 ? active : count;
        const uint64_t bytes = n * (mHalf ? mT.halfSize : vs);
        const uint64_t chunkStart = mS.pos();
        if (mHalf && n == 0) {
            // io::HalfReader reads nothing for no values (the full-size reader still reads the
            // chunk's size).
        } else if (mCompression & (kCompressZip | kCompressBlosc)) {
            const int64_t chunk = mS.get<int64_t>(mWhere + " compressed chunk size");
            if (chunk <= 0) {
                if (uint64_t(-chunk) != bytes)
                    throw Damaged{mWhere + " holds a " + std::to_string(-chunk) +
                                  "-byte raw chunk where " + std::to_string(bytes) +
                                  " bytes belong"};
                mS.skip(bytes, mWhere + " values");
            } else if (!mLeaf || mDecompress) {
                // A delay-loaded leaf whose chunk fails to decompress later crashes OpenVDB
                // 10 when the tree is freed (its buffer stays marked out of core), so such
                // readers have every leaf chunk decompressed here first, one at a time. An
                // internal node's chunk that fails leaks the node (RootNode::readTopology holds
                // it by a raw pointer): those are few, and always decompressed here.
                mS.need(uint64_t(chunk), mWhere + " compressed values (declared " +
                                             std::to_string(chunk) + " bytes)");
                std::string packed(8 + size_t(chunk), '\0');
                mS.seek(chunkStart, mWhere);
                mS.read(packed.data(), packed.size(), mWhere + " compressed values");
                std::vector<char> values(static_cast<size_t>(bytes));
                std::istringstream in(packed);
                try {
                    if (mCompression & kCompressBlosc)
                        openvdb::io::bloscFromStream(in, values.data(), values.size());
                    else
                        openvdb::io::unzipFromStream(in, values.data(), values.size());
                } catch (const openvdb::Exception& e) {
                    throw Damaged{mWhere + " leaf values at offset " + std::to_string(chunkStart) +
                                  " do not decompress (" + excerpt(e.what(), 120) + ")"};
                }
            } else {
                mS.skip(uint64_t(chunk), mWhere + " compressed values (declared " +
                                             std::to_string(chunk) + " bytes)");
            }
        } else {
            mS.skip(bytes, mWhere + " values");
        }
        chunkInfo.bytes = mS.pos() - chunkStart;
        if (mLeaf) mChunks.push_back(chunkInfo);
    }

    static uint64_t popcount(const std::vector<uint64_t>& words) {
        return popcount(words.data(), words.size());
    }
    static uint64_t popcount(const uint64_t* words, size_t n) {
        uint64_t c = 0;
        for (size_t i = 0; i < n; ++i)
            c += uint64_t(__builtin_popcountll(words[i]));
        return c;
    }

    Scan& mS;
    TreeType mT;
    bool mHalf;
    uint32_t mCompression;
    std::string mWhere;
    std::map<std::tuple<int32_t, int32_t, int32_t>, std::vector<LeafMask>> mRootChildren;
    bool mDecompress;
    std::vector<LeafChunk> mChunks;
    bool mLeaf = false;
};

// The delayed-load table must describe the leaves the file holds: OpenVDB indexes it by leaf
// (an assertion, or a read past its end) and seeks by its sizes.
void checkDelayedLoad(const DelayedLoad& d, const TreeScan& tree, const TreeType& t,
                      uint32_t compression, const std::string& where) {
    if (!d.present || d.raw.empty()) return;
    if (d.leaves != tree.leafCount())
        throw Damaged{where + "'s delayed-load table lists " + std::to_string(d.leaves) +
                      " leaves; the tree has " + std::to_string(tree.leafCount())};
    if (t.isBool || t.isMask) return; // their leaves are never delay-loaded
    const bool sized = compression & (kCompressZip | kCompressBlosc);
    if (sized && !d.hasSizes) throw Damaged{where + "'s delayed-load table has no chunk sizes"};
    openvdb::io::DelayedLoadMetadata table;
    std::istringstream in(d.raw);
    try {
        table.read(in);
    } catch (const openvdb::Exception& e) {
        throw Damaged{where + "'s delayed-load table cannot be read (" + excerpt(e.what(), 120) +
                      ")"};
    }
    if (!in) throw Damaged{where + "'s delayed-load table cannot be read"};
    const auto& chunks = tree.chunks();
    for (size_t i = 0; i < chunks.size(); ++i) {
        if ((compression & kCompressActiveMask) && table.getMask(i) != chunks[i].flag)
            throw Damaged{where + "'s delayed-load table disagrees with leaf " + std::to_string(i) +
                          " (mask flag)"};
        if (sized && uint64_t(table.getCompressedSize(i)) != chunks[i].bytes)
            throw Damaged{where + "'s delayed-load table disagrees with leaf " + std::to_string(i) +
                          " (chunk size)"};
    }
}

struct Descriptor {
    std::string name, type;
    bool instance = false;
};

// Archive::readGrid: compression, metadata, transform, topology, buffers.
void scanGrid(Scan& s, const Descriptor& d, bool decompress) {
    const std::string where = "grid '" + excerpt(d.name, 60) + "'";
    const uint32_t compression = s.get<uint32_t>(where + " compression");
    DelayedLoad delayed;
    scanMetaMap(s, where, &delayed);
    const std::string map = s.string(where + " transform type");
    const size_t mapBytes = mapSize(map);
    if (!mapBytes) return; // a map without a fixed layout: OpenVDB checks the rest
    s.skip(mapBytes, where + " transform");
    if (d.instance) return;
    static const std::string kHalf = "_HalfFloat";
    std::string type = d.type;
    const bool half = type.size() > kHalf.size() &&
                      type.compare(type.size() - kHalf.size(), kHalf.size(), kHalf) == 0;
    if (half) type.resize(type.size() - kHalf.size());
    TreeType t;
    if (!treeType(type, t)) return;
    TreeScan tree(s, t, half, compression, where, decompress);
    tree.topology();
    tree.buffers();
    checkDelayedLoad(delayed, tree, t, compression, where);
}

void scanFile(std::ifstream& in, uint64_t size, bool decompress) {
    Scan s(in, size);
    if (s.get<int64_t>("the header") != kMagic)
        throw Damaged{"it does not start with OpenVDB's magic number"};
    const uint32_t version = s.get<uint32_t>("the format version");
    // OpenVDB reads older layouts (and tries newer ones) by rules this scan does not follow;
    // files older than OpenVDB 3 (2014) are refused rather than read unchecked.
    if (version < kVersionNodeMaskCompression || version > openvdb::OPENVDB_FILE_VERSION)
        throw Damaged{"its format version is " + std::to_string(version) + "; Metamer reads " +
                      std::to_string(kVersionNodeMaskCompression) + " to " +
                      std::to_string(openvdb::OPENVDB_FILE_VERSION) + " (OpenVDB 3 and later)"};
    s.skip(8, "the library version");
    const bool offsets = s.get<char>("the header") != 0;
    s.skip(36, "the header UUID");
    scanMetaMap(s, "the file's");
    const uint32_t grids = s.get<uint32_t>("the grid count");
    if (uint64_t(grids) * 8 > s.left())
        throw Damaged{"it declares " + std::to_string(grids) + " grids, more than its " +
                      std::to_string(s.left()) + " remaining bytes can hold"};
    for (uint32_t g = 0; g < grids; ++g) {
        Descriptor d;
        d.name = s.string("grid " + std::to_string(g + 1) + " name");
        d.type = s.string("grid '" + excerpt(d.name, 60) + "' type");
        d.instance = !s.string("grid '" + excerpt(d.name, 60) + "' parent").empty();
        // The three offsets are written in either case (zeros in a stream).
        const int64_t gridPos = s.get<int64_t>("grid offsets");
        const int64_t blockPos = s.get<int64_t>("grid offsets");
        const int64_t endPos = s.get<int64_t>("grid offsets");
        if (!offsets) {
            scanGrid(s, d, decompress);
            continue;
        }
        // An instance has no blocks of its own (blockPos 0).
        const int64_t blocks = d.instance && blockPos == 0 ? gridPos : blockPos;
        if (gridPos < int64_t(s.pos()) || blocks < gridPos || endPos < blocks ||
            uint64_t(endPos) > size)
            throw Damaged{"grid '" + excerpt(d.name, 60) + "' has offsets " +
                          std::to_string(gridPos) + ", " + std::to_string(blockPos) + ", " +
                          std::to_string(endPos) + " that do not fit the file (" +
                          std::to_string(size) + " bytes)"};
        s.seek(uint64_t(gridPos), "grid '" + excerpt(d.name, 60) + "'");
        scanGrid(s, d, decompress);
        s.seek(uint64_t(endPos), "grid '" + excerpt(d.name, 60) + "' end");
    }
}

/// openvdb::io::File::write with the stream in our hands (Archive's writer is protected).
class StreamArchive : public openvdb::io::Archive {
public:
    void writeTo(std::ostream& os, const openvdb::GridCPtrVec& grids,
                 const openvdb::MetaMap& meta) const {
        Archive::write(os, grids, /*seekable=*/true, meta);
    }
};

} // namespace

void checkVdbFile(const std::string& name, bool forDelayedLoading) {
    // "-": standard input's spooled copy; messages keep the name given.
    const std::string path = inputPath(name);
    struct stat st;
    if (::stat(path.c_str(), &st) != 0)
        throw InputError("read " + name + ": " + std::strerror(errno));
    using Key = std::tuple<std::string, off_t, long, long, bool>;
    static std::mutex sMutex;
    static std::set<Key> sChecked;
    const Key key{path, st.st_size, long(st.st_mtim.tv_sec), st.st_mtim.tv_nsec, forDelayedLoading};
    {
        const std::lock_guard<std::mutex> lock(sMutex);
        if (sChecked.count(key)) return;
    }
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError("read " + name + ": cannot open it: " + std::strerror(errno));
    try {
        scanFile(in, uint64_t(st.st_size), forDelayedLoading);
    } catch (const Damaged& d) {
        throw InputError("read " + name + ": damaged or truncated VDB: " + d.what);
    } catch (const openvdb::Exception& e) {
        throw InputError("read " + name +
                         ": damaged or truncated VDB (OpenVDB: " + excerpt(e.what(), 200) + ")");
    }
    const std::lock_guard<std::mutex> lock(sMutex);
    sChecked.insert(key);
}

void writeVdbFile(const std::string& finalPath, const std::string& tempPath,
                  const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& meta) {
    const std::string where = "write " + finalPath;
    std::ofstream os(tempPath, std::ios::out | std::ios::binary | std::ios::trunc);
    if (!os) throw InputError(where + ": cannot create " + tempPath + ": " + std::strerror(errno));
    try {
        StreamArchive().writeTo(os, grids, meta);
    } catch (const openvdb::Exception& e) {
        throw InputError(where + ": " + excerpt(e.what(), 300));
    }
    const std::streamoff end = os.tellp();
    if (!os || !os.flush() || end < 0)
        throw InputError(where + ": cannot write " + tempPath + ": " + std::strerror(errno) +
                         " (is the disk full?)");
    os.close();
    if (os.fail())
        throw InputError(where + ": cannot finish " + tempPath + ": " + std::strerror(errno));
    makeVdbUuidDeterministic(tempPath);
    struct stat st;
    if (::stat(tempPath.c_str(), &st) != 0 || st.st_size != end)
        throw InputError(where + ": " + tempPath + " does not hold the " + std::to_string(end) +
                         " bytes written (is the disk full?)");
}

void writeVdbFile(const std::string& finalPath, const std::string& tempPath,
                  const openvdb::GridPtrVec& grids, const openvdb::MetaMap& meta) {
    openvdb::GridCPtrVec c(grids.begin(), grids.end());
    writeVdbFile(finalPath, tempPath, c, meta);
}

} // namespace metamer
