// STL, binary and ASCII.
//
// Binary when the file is exactly 84 + 50 n bytes for the n in its header (binary files may
// start with "solid" too, e.g. SolidWorks'); otherwise ASCII, which must start with "solid".
// ASCII: `solid [name]`, then `facet normal nx ny nz` / `outer loop` / `vertex x y z` (3, or
// more: fan-triangulated) / `endloop` / `endfacet`, ..., `endsolid`; several solids in one
// file are read one after the other; keywords in any case. Facet normals are ignored (the
// vertex order gives the orientation). Colour conventions in the binary attribute bytes
// (VisCAM and Magics disagree on the channel order) are not read.
//
// STL stores each triangle's corners separately; bit-identical positions are merged into one
// vertex so that the mesh has connectivity (MeshRepair orients and closes by shared edges).
//
// Why not OpenMesh's STL reader (probed): a binary file cut short is read as success with no
// faces, and an ASCII file that ends mid-facet likewise, without a message.
#include "ReaderSupport.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <unordered_map>

namespace metamer {
namespace detail {

namespace {

struct PositionKey {
    uint64_t x, y, z;
    bool operator==(const PositionKey& o) const { return x == o.x && y == o.y && z == o.z; }
};

struct PositionKeyHash {
    size_t operator()(const PositionKey& k) const {
        uint64_t h = k.x * 0x9E3779B97F4A7C15ull;
        h ^= (k.y + 0x632BE59BD9B4E019ull + (h << 6) + (h >> 2));
        h ^= (k.z + 0x85157AF5ull + (h << 6) + (h >> 2));
        return size_t(h);
    }
};

/// Merges bit-identical corner positions into shared vertices.
class VertexWelder {
public:
    explicit VertexWelder(MeshPart& part) : mPart(part) {}

    uint32_t add(const glm::dvec3& p) {
        // +0.0 and -0.0 are the same point.
        const glm::dvec3 q(p.x == 0 ? 0.0 : p.x, p.y == 0 ? 0.0 : p.y, p.z == 0 ? 0.0 : p.z);
        PositionKey key;
        std::memcpy(&key.x, &q.x, 8);
        std::memcpy(&key.y, &q.y, 8);
        std::memcpy(&key.z, &q.z, 8);
        const auto [it, inserted] = mIndex.emplace(key, uint32_t(mPart.positions.size()));
        if (inserted) mPart.positions.push_back(q);
        return it->second;
    }

private:
    MeshPart& mPart;
    std::unordered_map<PositionKey, uint32_t, PositionKeyHash> mIndex;
};

void readBinaryStl(const std::string& data, uint32_t count, MeshPart& part) {
    part.triangles.reserve(count);
    VertexWelder welder(part);
    for (uint32_t f = 0; f < count; ++f) {
        const char* record = data.data() + 84 + size_t(f) * 50;
        float v[9];
        std::memcpy(v, record + 12, sizeof(v)); // after the normal; little endian on disk
        uint32_t corners[3];
        for (int k = 0; k < 3; ++k) {
            const glm::dvec3 p(v[3 * k], v[3 * k + 1], v[3 * k + 2]);
            if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
                failMesh(part.sourceFile,
                         "triangle " + std::to_string(f) + " has a NaN or infinite coordinate");
            corners[k] = welder.add(p);
        }
        part.triangles.emplace_back(corners[0], corners[1], corners[2]);
    }
}

void readAsciiStl(const std::string& data, MeshPart& part) {
    const std::string& path = part.sourceFile;
    TextLines lines(data, path);
    std::string_view line;
    std::vector<std::string_view> tokens;
    VertexWelder welder(part);
    std::vector<uint32_t> loop;
    enum class State { Outside, InSolid, InFacet, InLoop, AfterLoop } state = State::Outside;
    size_t facetLine = 0;
    while (lines.next(line)) {
        splitTokens(line, tokens);
        if (tokens.empty()) continue;
        const std::string_view key = tokens[0];
        const auto expect = [&](const char* what) {
            failMeshLine(path, lines.lineNumber(),
                         "expected " + std::string(what) + ", found '" +
                             std::string(key.substr(0, 40)) + "'");
        };
        switch (state) {
        case State::Outside:
            if (!equalsNoCase(key, "solid")) expect("'solid'");
            state = State::InSolid;
            break;
        case State::InSolid:
            if (equalsNoCase(key, "endsolid")) {
                state = State::Outside;
            } else if (equalsNoCase(key, "facet")) {
                state = State::InFacet;
                facetLine = lines.lineNumber();
            } else {
                expect("'facet' or 'endsolid'");
            }
            break;
        case State::InFacet:
            if (!equalsNoCase(key, "outer") || tokens.size() != 2 ||
                !equalsNoCase(tokens[1], "loop"))
                expect("'outer loop'");
            loop.clear();
            state = State::InLoop;
            break;
        case State::InLoop:
            if (equalsNoCase(key, "vertex")) {
                if (tokens.size() != 4)
                    failMeshLine(path, lines.lineNumber(), "'vertex' needs 3 numbers");
                double x[3];
                for (int k = 0; k < 3; ++k)
                    if (!parseNumber(tokens[k + 1], x[k]) || !std::isfinite(x[k]))
                        failMeshLine(path, lines.lineNumber(),
                                     "'" + std::string(tokens[k + 1]) + "' is not a finite number");
                loop.push_back(welder.add(glm::dvec3(x[0], x[1], x[2])));
            } else if (equalsNoCase(key, "endloop")) {
                if (loop.size() < 3)
                    failMeshLine(path, lines.lineNumber(), "a facet needs at least 3 vertices");
                appendFan(part, loop.data(), loop.size());
                state = State::AfterLoop;
            } else {
                expect("'vertex' or 'endloop'");
            }
            break;
        case State::AfterLoop:
            if (!equalsNoCase(key, "endfacet")) expect("'endfacet'");
            state = State::InSolid;
            break;
        }
    }
    if (state == State::InSolid)
        failMesh(path, "the file ends without 'endsolid' (truncated ASCII STL?)");
    if (state != State::Outside)
        failMesh(path, "the file ends inside the facet that starts at line " +
                           std::to_string(facetLine) + " (truncated ASCII STL)");
}

} // namespace

MeshPart readStlFile(const std::string& path, const MeshReadOptions& /*options*/) {
    const std::string data = readWholeFile(path);
    MeshPart part;
    part.name = std::filesystem::path(path).stem().string();
    part.sourceFile = path;

    uint32_t count = 0;
    if (data.size() >= 84) std::memcpy(&count, data.data() + 80, 4);
    const uint64_t binarySize = 84 + 50 * uint64_t(count);
    if (data.size() >= 84 && data.size() == binarySize) {
        readBinaryStl(data, count, part);
        return part;
    }
    const size_t start = data.find_first_not_of(" \t\r\n");
    const bool saysSolid = start != std::string::npos && data.size() - start >= 5 &&
                           equalsNoCase(std::string_view(data).substr(start, 5), "solid");
    // Binary STL headers may say "solid" too; bytes no text file has tell them apart, so that
    // a damaged binary file gets the size message rather than a text-parsing one.
    const std::string_view lead = std::string_view(data).substr(0, 1024);
    const bool looksBinary = std::any_of(
        lead.begin(), lead.end(), [](char c) { return static_cast<unsigned char>(c) < 0x09; });
    if (saysSolid && !looksBinary) {
        readAsciiStl(data, part);
        return part;
    }
    if (data.size() < 84)
        failMesh(path, "not an STL file (" + std::to_string(data.size()) +
                           " bytes, shorter than a binary STL header, and not 'solid ...')");
    failMesh(path, std::string("not a valid STL file: ") +
                       (saysSolid ? "it starts with 'solid' but holds binary data"
                                  : "not ASCII (no 'solid' at the start)") +
                       ", and as binary STL the header's " + std::to_string(count) +
                       " triangles need " + std::to_string(binarySize) +
                       " bytes, but the file has " + std::to_string(data.size()) +
                       (data.size() < binarySize ? " (truncated?)" : ""));
}

} // namespace detail
} // namespace metamer
