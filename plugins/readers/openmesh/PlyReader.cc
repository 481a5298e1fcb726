// Stanford PLY, ASCII and binary (little and big endian).
//
// Read: vertex x y z (any scalar type); vertex colour red/green/blue[/alpha] (also diffuse_*),
// integers scaled by their type's maximum (uchar / 255), floats as they are; vertex texture
// coordinates u v (also s t, texture_u texture_v); face vertex_indices (or vertex_index) lists,
// fan-triangulated; face colours; MeshLab's textures: `comment TextureFile NAME` (one per
// texture, NAME may hold spaces, relative to the PLY file), the per-face `texcoord` list
// (u0 v0 u1 v1 ...) and `texnumber`. Face and vertex colours are both kept when both exist
// (cycloidal.ply has per-face RGBA and constant white vertex RGBA; Mesh.h multiplies them).
// Other elements and properties are skipped. v = 0 is the image's bottom row, as in MeshLab.
//
// Why not OpenMesh's PLY reader (probed on the third-party meshes of the shared data set):
// OpenMesh 9 does not know the per-face texcoord list, so fuze.ply is misread from its first
// face on; on a truncated ASCII file it repeats the last face and reports success; float
// colours are truncated to bytes; an out-of-range index is only a warning; and list lengths are
// not checked against the file size (a hostile count makes it loop for minutes).
#include "ReaderSupport.h"

#include <metamer/core/Log.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

namespace metamer {
namespace detail {

namespace {

/// A value read from the file, for a message: integers as integers, anything else (1e255, nan)
/// as %g.
std::string numberText(double v) {
    char text[32];
    std::snprintf(text, sizeof text, "%.15g", v);
    return text;
}

enum class PlyType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

bool plyTypeFromName(std::string_view name, PlyType& type) {
    static const struct {
        const char* name;
        PlyType type;
    } sNames[] = {
        {"char", PlyType::Int8},      {"int8", PlyType::Int8},       {"uchar", PlyType::UInt8},
        {"uint8", PlyType::UInt8},    {"short", PlyType::Int16},     {"int16", PlyType::Int16},
        {"ushort", PlyType::UInt16},  {"uint16", PlyType::UInt16},   {"int", PlyType::Int32},
        {"int32", PlyType::Int32},    {"uint", PlyType::UInt32},     {"uint32", PlyType::UInt32},
        {"float", PlyType::Float32},  {"float32", PlyType::Float32}, {"double", PlyType::Float64},
        {"float64", PlyType::Float64}};
    for (const auto& n : sNames)
        if (name == n.name) {
            type = n.type;
            return true;
        }
    return false;
}

size_t plySize(PlyType t) {
    switch (t) {
    case PlyType::Int8:
    case PlyType::UInt8:
        return 1;
    case PlyType::Int16:
    case PlyType::UInt16:
        return 2;
    case PlyType::Int32:
    case PlyType::UInt32:
    case PlyType::Float32:
        return 4;
    case PlyType::Float64:
        return 8;
    }
    return 1;
}

bool plyIsInteger(PlyType t) {
    return t != PlyType::Float32 && t != PlyType::Float64;
}

/// The value that means "full intensity" for a colour stored in this type.
double plyColorScale(PlyType t) {
    switch (t) {
    case PlyType::Int8:
        return 127.0;
    case PlyType::UInt8:
        return 255.0;
    case PlyType::Int16:
        return 32767.0;
    case PlyType::UInt16:
        return 65535.0;
    case PlyType::Int32:
        return 2147483647.0;
    case PlyType::UInt32:
        return 4294967295.0;
    default:
        return 1.0;
    }
}

enum class Role { Other, X, Y, Z, R, G, B, A, U, V, Indices, Texcoord, TexNumber };

struct PlyProperty {
    std::string name;
    PlyType type = PlyType::Float32;
    bool isList = false;
    PlyType countType = PlyType::UInt8;
    Role role = Role::Other;
};

struct PlyElement {
    std::string name;
    uint64_t count = 0;
    std::vector<PlyProperty> properties;
};

enum class PlyFormat { Ascii, BinaryLittle, BinaryBig };

/// Binary values, bounds-checked; `what()` says where the cursor is for messages.
class BinarySource {
public:
    BinarySource(std::string_view body, bool bigEndian, const std::string& path)
        : mBody(body), mSwap(bigEndian != hostIsBigEndian()), mPath(path) {}

    size_t remaining() const { return mBody.size() - mPos; }

    double scalar(PlyType t, const char* context) {
        const size_t n = plySize(t);
        if (remaining() < n) truncated(context);
        unsigned char b[8];
        std::memcpy(b, mBody.data() + mPos, n);
        mPos += n;
        if (mSwap)
            for (size_t i = 0; i < n / 2; ++i)
                std::swap(b[i], b[n - 1 - i]);
        switch (t) {
        case PlyType::Int8:
            return double(static_cast<int8_t>(b[0]));
        case PlyType::UInt8:
            return double(b[0]);
        case PlyType::Int16: {
            int16_t v;
            std::memcpy(&v, b, 2);
            return double(v);
        }
        case PlyType::UInt16: {
            uint16_t v;
            std::memcpy(&v, b, 2);
            return double(v);
        }
        case PlyType::Int32: {
            int32_t v;
            std::memcpy(&v, b, 4);
            return double(v);
        }
        case PlyType::UInt32: {
            uint32_t v;
            std::memcpy(&v, b, 4);
            return double(v);
        }
        case PlyType::Float32: {
            float v;
            std::memcpy(&v, b, 4);
            return double(v);
        }
        case PlyType::Float64: {
            double v;
            std::memcpy(&v, b, 8);
            return v;
        }
        }
        return 0;
    }

    /// Minimum bytes one value of this type takes in the file.
    static size_t minBytes(PlyType t) { return plySize(t); }

    [[noreturn]] void truncated(const char* context) const {
        failMesh(mPath, std::string("the file ends in the middle of ") + context +
                            " (truncated binary PLY)");
    }

private:
    static bool hostIsBigEndian() {
        const uint16_t one = 1;
        unsigned char b;
        std::memcpy(&b, &one, 1);
        return b == 0;
    }
    std::string_view mBody;
    size_t mPos = 0;
    bool mSwap;
    const std::string& mPath;
};

/// ASCII values: whitespace-separated tokens, counting lines for messages.
class AsciiSource {
public:
    AsciiSource(std::string_view body, size_t firstLine, const std::string& path)
        : mBody(body), mLine(firstLine), mPath(path) {}

    size_t remaining() const { return mBody.size() - mPos; }

    double scalar(PlyType t, const char* context) {
        while (mPos < mBody.size()) {
            const char c = mBody[mPos];
            if (c == '\n') ++mLine;
            if (c != ' ' && c != '\t' && c != '\r' && c != '\n' && c != '\f' && c != '\v') break;
            ++mPos;
        }
        if (mPos >= mBody.size())
            failMesh(mPath, std::string("the file ends in the middle of ") + context +
                                " (truncated ASCII PLY)");
        const size_t start = mPos;
        while (mPos < mBody.size()) {
            const char c = mBody[mPos];
            if (c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v') break;
            ++mPos;
        }
        const std::string_view token = mBody.substr(start, mPos - start);
        double value;
        if (!parseNumber(token, value))
            failMeshLine(mPath, mLine,
                         "'" + std::string(token.substr(0, 40)) + "' is not a number (in " +
                             context + ")");
        if (plyIsInteger(t) && std::isfinite(value) && value != std::floor(value))
            failMeshLine(mPath, mLine,
                         "'" + std::string(token) + "' is not an integer (in " + context + ")");
        return value;
    }

    /// An ASCII value takes at least one character and one separator (the last may end the file).
    static size_t minBytes(PlyType) { return 1; }

    [[noreturn]] void truncated(const char* context) const {
        failMesh(mPath, std::string("the file ends in the middle of ") + context);
    }

private:
    std::string_view mBody;
    size_t mPos = 0;
    size_t mLine;
    const std::string& mPath;
};

struct PlyHeader {
    PlyFormat format = PlyFormat::Ascii;
    std::vector<PlyElement> elements;
    std::vector<std::string> textureFiles;
    size_t bodyOffset = 0;
    size_t bodyFirstLine = 1;
};

PlyHeader parseHeader(const std::string& data, const std::string& path) {
    if (data.compare(0, 3, "ply") != 0 || (data.size() > 3 && data[3] != '\n' && data[3] != '\r'))
        failMesh(path, "not a PLY file (it does not start with 'ply')");
    // The header is text and short; a file without end_header in its first megabyte is not PLY
    // (and scanning further could take long on a huge binary blob).
    const size_t limit = std::min<size_t>(data.size(), size_t(1) << 20);
    size_t end = std::string_view(data).substr(0, limit).find("end_header");
    while (end != std::string::npos && (end == 0 || data[end - 1] != '\n'))
        end = std::string_view(data).substr(0, limit).find("end_header", end + 1);
    if (end == std::string::npos) failMesh(path, "PLY header without 'end_header'");
    size_t bodyOffset = data.find('\n', end);
    bodyOffset = bodyOffset == std::string::npos ? data.size() : bodyOffset + 1;

    PlyHeader header;
    header.bodyOffset = bodyOffset;
    const std::string_view text = std::string_view(data).substr(0, bodyOffset);
    TextLines lines(text, path);
    std::string_view line;
    std::vector<std::string_view> tokens;
    bool sawFormat = false;
    lines.next(line); // "ply"
    while (lines.next(line)) {
        splitTokens(line, tokens);
        if (tokens.empty()) continue;
        const std::string_view key = tokens[0];
        const auto fail = [&](const std::string& what) {
            failMeshLine(path, lines.lineNumber(), "PLY header: " + what);
        };
        if (key == "comment") {
            // MeshLab: "comment TextureFile NAME"; NAME is the rest of the line.
            const std::string_view rest = trim(line.substr(line.find("comment") + 7));
            if (rest.compare(0, 11, "TextureFile") == 0 &&
                (rest.size() == 11 || rest[11] == ' ' || rest[11] == '\t')) {
                const std::string_view name = trim(rest.substr(11));
                if (!name.empty()) header.textureFiles.emplace_back(name);
            }
        } else if (key == "obj_info") {
        } else if (key == "format") {
            if (tokens.size() != 3) fail("format needs a type and a version");
            if (tokens[1] == "ascii")
                header.format = PlyFormat::Ascii;
            else if (tokens[1] == "binary_little_endian")
                header.format = PlyFormat::BinaryLittle;
            else if (tokens[1] == "binary_big_endian")
                header.format = PlyFormat::BinaryBig;
            else
                fail("unknown format '" + std::string(tokens[1]) + "'");
            sawFormat = true;
        } else if (key == "element") {
            int64_t count;
            if (tokens.size() != 3 || !parseInteger(tokens[2], count) || count < 0)
                fail("element needs a name and a count >= 0");
            header.elements.push_back({std::string(tokens[1]), uint64_t(count), {}});
        } else if (key == "property") {
            if (header.elements.empty()) fail("property before the first element");
            PlyProperty p;
            if (tokens.size() == 5 && tokens[1] == "list") {
                p.isList = true;
                if (!plyTypeFromName(tokens[2], p.countType) || !plyIsInteger(p.countType) ||
                    !plyTypeFromName(tokens[3], p.type))
                    fail("bad list property types");
                p.name = std::string(tokens[4]);
            } else if (tokens.size() == 3) {
                if (!plyTypeFromName(tokens[1], p.type))
                    fail("unknown property type '" + std::string(tokens[1]) + "'");
                p.name = std::string(tokens[2]);
            } else {
                fail("property needs a type and a name");
            }
            header.elements.back().properties.push_back(p);
        } else if (key == "end_header") {
            break;
        } else {
            fail("unknown keyword '" + std::string(key.substr(0, 40)) + "'");
        }
    }
    if (!sawFormat) failMesh(path, "PLY header without a format line");
    header.bodyFirstLine = lines.lineNumber() + 1;
    return header;
}

void assignRoles(PlyElement& e, const std::string& path) {
    for (auto& p : e.properties) {
        const std::string& n = p.name;
        Role r = Role::Other;
        if (e.name == "vertex" && !p.isList) {
            if (n == "x")
                r = Role::X;
            else if (n == "y")
                r = Role::Y;
            else if (n == "z")
                r = Role::Z;
            else if (n == "red" || n == "diffuse_red")
                r = Role::R;
            else if (n == "green" || n == "diffuse_green")
                r = Role::G;
            else if (n == "blue" || n == "diffuse_blue")
                r = Role::B;
            else if (n == "alpha" || n == "diffuse_alpha")
                r = Role::A;
            else if (n == "u" || n == "s" || n == "texture_u" || n == "texture_s")
                r = Role::U;
            else if (n == "v" || n == "t" || n == "texture_v" || n == "texture_t")
                r = Role::V;
        } else if (e.name == "face") {
            if (p.isList && (n == "vertex_indices" || n == "vertex_index")) {
                if (!plyIsInteger(p.type))
                    failMesh(path, "PLY face " + n + " must be an integer list");
                r = Role::Indices;
            } else if (p.isList && n == "texcoord") {
                r = Role::Texcoord;
            } else if (!p.isList) {
                if (n == "red" || n == "diffuse_red")
                    r = Role::R;
                else if (n == "green" || n == "diffuse_green")
                    r = Role::G;
                else if (n == "blue" || n == "diffuse_blue")
                    r = Role::B;
                else if (n == "alpha" || n == "diffuse_alpha")
                    r = Role::A;
                else if (n == "texnumber")
                    r = Role::TexNumber;
            }
        }
        p.role = r;
    }
}

template <typename Source>
void readBody(Source& src, std::vector<PlyElement>& elements, const std::string& path,
              MeshPart& part, std::vector<glm::vec2>& vertexUv, bool& anyFaceTexcoords,
              std::vector<int32_t>& texNumber) {
    const auto countOf = [&](const char* name) -> uint64_t {
        for (const auto& e : elements)
            if (e.name == name) return e.count;
        return 0;
    };
    const uint64_t vertexCount = countOf("vertex");
    std::vector<uint32_t> corners;
    std::vector<glm::vec2> faceUv;
    uint64_t maxIndex = 0, maxIndexFace = 0;
    bool anyIndex = false;

    for (const auto& e : elements) {
        if (e.properties.empty() || e.count == 0) continue;
        // Refuse counts the remaining bytes cannot hold before reserving anything.
        size_t minBytes = 0;
        for (const auto& p : e.properties)
            minBytes += Source::minBytes(p.isList ? p.countType : p.type);
        if (e.count > src.remaining() / minBytes)
            failMesh(path, "the header says " + std::to_string(e.count) + " " + e.name +
                               " elements, but only " + std::to_string(src.remaining()) +
                               " bytes follow (truncated or damaged file)");
        const bool isVertex = e.name == "vertex", isFace = e.name == "face";
        const std::string context = "element '" + e.name + "'";
        if (isVertex) {
            part.positions.reserve(e.count);
            bool hasColor = false, hasUv = false;
            for (const auto& p : e.properties) {
                hasColor |= p.role == Role::R || p.role == Role::G || p.role == Role::B ||
                            p.role == Role::A;
                hasUv |= p.role == Role::U || p.role == Role::V;
            }
            if (hasColor) part.vertexColors.reserve(e.count);
            if (hasUv) vertexUv.reserve(e.count);
            for (uint64_t i = 0; i < e.count; ++i) {
                glm::dvec3 x(0.0);
                glm::vec4 c(1.0f);
                glm::vec2 uv(0.0f);
                for (const auto& p : e.properties) {
                    if (p.isList) {
                        const double n = src.scalar(p.countType, context.c_str());
                        if (!(n >= 0) ||
                            n * double(Source::minBytes(p.type)) > double(src.remaining()))
                            failMesh(path, "vertex " + std::to_string(i) + ": list '" + p.name +
                                               "' is longer than the rest of the file");
                        for (uint64_t k = 0; k < uint64_t(n); ++k)
                            src.scalar(p.type, context.c_str());
                        continue;
                    }
                    const double v = src.scalar(p.type, context.c_str());
                    switch (p.role) {
                    case Role::X:
                        x.x = v;
                        break;
                    case Role::Y:
                        x.y = v;
                        break;
                    case Role::Z:
                        x.z = v;
                        break;
                    case Role::R:
                        c.r = float(v / plyColorScale(p.type));
                        break;
                    case Role::G:
                        c.g = float(v / plyColorScale(p.type));
                        break;
                    case Role::B:
                        c.b = float(v / plyColorScale(p.type));
                        break;
                    case Role::A:
                        c.a = float(v / plyColorScale(p.type));
                        break;
                    case Role::U:
                        uv.x = float(v);
                        break;
                    case Role::V:
                        uv.y = float(v);
                        break;
                    default:
                        break;
                    }
                }
                if (!std::isfinite(x.x) || !std::isfinite(x.y) || !std::isfinite(x.z))
                    failMesh(path,
                             "vertex " + std::to_string(i) + " has a NaN or infinite coordinate");
                part.positions.push_back(x);
                if (hasColor) part.vertexColors.push_back(c);
                if (hasUv) vertexUv.push_back(uv);
            }
        } else if (isFace) {
            bool hasIndices = false, hasColor = false;
            for (const auto& p : e.properties) {
                hasIndices |= p.role == Role::Indices;
                hasColor |= p.role == Role::R || p.role == Role::G || p.role == Role::B ||
                            p.role == Role::A;
            }
            if (!hasIndices) failMesh(path, "PLY face element without a vertex_indices list");
            part.triangles.reserve(e.count);
            for (uint64_t f = 0; f < e.count; ++f) {
                corners.clear();
                faceUv.clear();
                glm::vec4 c(1.0f);
                int32_t tex = -1;
                bool hasTexList = false;
                for (const auto& p : e.properties) {
                    if (p.isList) {
                        const double n = src.scalar(p.countType, context.c_str());
                        if (!(n >= 0) ||
                            n * double(Source::minBytes(p.type)) > double(src.remaining()))
                            failMesh(path, "face " + std::to_string(f) + ": list '" + p.name +
                                               "' is longer than the rest of the file");
                        const uint64_t count = uint64_t(n);
                        if (p.role == Role::Indices) {
                            for (uint64_t k = 0; k < count; ++k) {
                                const double v = src.scalar(p.type, context.c_str());
                                // Negated so that NaN is refused; the value is printed as
                                // a double (1e255 has no int64_t).
                                if (!(v >= 0 && v < double(std::numeric_limits<uint32_t>::max())))
                                    failMesh(path, "face " + std::to_string(f) +
                                                       " has vertex index " + numberText(v));
                                corners.push_back(uint32_t(v));
                                if (!anyIndex || uint64_t(v) > maxIndex) {
                                    maxIndex = uint64_t(v);
                                    maxIndexFace = f;
                                    anyIndex = true;
                                }
                            }
                        } else if (p.role == Role::Texcoord) {
                            hasTexList = true;
                            if (count % 2 != 0)
                                failMesh(path, "face " + std::to_string(f) +
                                                   ": texcoord list of odd length " +
                                                   std::to_string(count));
                            for (uint64_t k = 0; k < count; k += 2) {
                                const double u = src.scalar(p.type, context.c_str());
                                const double v = src.scalar(p.type, context.c_str());
                                faceUv.emplace_back(float(u), float(v));
                            }
                        } else {
                            for (uint64_t k = 0; k < count; ++k)
                                src.scalar(p.type, context.c_str());
                        }
                        continue;
                    }
                    const double v = src.scalar(p.type, context.c_str());
                    switch (p.role) {
                    case Role::R:
                        c.r = float(v / plyColorScale(p.type));
                        break;
                    case Role::G:
                        c.g = float(v / plyColorScale(p.type));
                        break;
                    case Role::B:
                        c.b = float(v / plyColorScale(p.type));
                        break;
                    case Role::A:
                        c.a = float(v / plyColorScale(p.type));
                        break;
                    case Role::TexNumber:
                        tex = v >= 0 ? int32_t(std::min(v, 1e9)) : -1; // NaN: none
                        break;
                    default:
                        break;
                    }
                }
                if (corners.size() < 3)
                    failMesh(path, "face " + std::to_string(f) + " has " +
                                       std::to_string(corners.size()) +
                                       " vertices; a face needs at least 3");
                if (hasTexList && faceUv.size() != corners.size())
                    failMesh(path, "face " + std::to_string(f) + " has " +
                                       std::to_string(corners.size()) + " vertices but " +
                                       std::to_string(faceUv.size()) + " texture coordinates");
                const size_t first = part.triangles.size();
                appendFan(part, corners.data(), corners.size());
                const size_t added = part.triangles.size() - first;
                if (hasColor) part.faceColors.insert(part.faceColors.end(), added, c);
                texNumber.insert(texNumber.end(), added, tex);
                if (hasTexList) {
                    anyFaceTexcoords = true;
                    // Faces before the first with a list get (0, 0); they have no texture.
                    part.cornerTexcoords.resize(3 * first, glm::vec2(0.0f));
                    for (size_t k = 1; k + 1 < faceUv.size(); ++k) {
                        part.cornerTexcoords.push_back(faceUv[0]);
                        part.cornerTexcoords.push_back(faceUv[k]);
                        part.cornerTexcoords.push_back(faceUv[k + 1]);
                    }
                }
            }
            if (anyFaceTexcoords) part.cornerTexcoords.resize(3 * part.triangles.size());
        } else {
            for (uint64_t i = 0; i < e.count; ++i)
                for (const auto& p : e.properties) {
                    if (p.isList) {
                        const double n = src.scalar(p.countType, context.c_str());
                        if (!(n >= 0) ||
                            n * double(Source::minBytes(p.type)) > double(src.remaining()))
                            failMesh(path, e.name + " " + std::to_string(i) + ": list '" + p.name +
                                               "' is longer than the rest of the file");
                        for (uint64_t k = 0; k < uint64_t(n); ++k)
                            src.scalar(p.type, context.c_str());
                    } else {
                        src.scalar(p.type, context.c_str());
                    }
                }
        }
    }
    if (anyIndex && maxIndex >= vertexCount)
        failMesh(path, "face " + std::to_string(maxIndexFace) + " refers to vertex " +
                           std::to_string(maxIndex) + ", but the file has " +
                           std::to_string(vertexCount) + " vertices");
}

} // namespace

MeshPart readPlyFile(const std::string& path, const MeshReadOptions& options) {
    const std::string data = readWholeFile(path);
    PlyHeader header = parseHeader(data, path);

    size_t vertexElements = 0, faceElements = 0;
    for (auto& e : header.elements) {
        assignRoles(e, path);
        vertexElements += e.name == "vertex";
        faceElements += e.name == "face";
    }
    if (vertexElements != 1) failMesh(path, "a PLY mesh needs exactly one 'vertex' element");
    for (const auto& e : header.elements)
        if (e.name == "vertex") {
            int xyz = 0;
            for (const auto& p : e.properties)
                xyz += p.role == Role::X || p.role == Role::Y || p.role == Role::Z;
            if (xyz != 3) failMesh(path, "PLY vertex element without x, y and z");
        }
    if (faceElements == 0) failMesh(path, "no faces (a point cloud cannot be printed)");
    if (faceElements > 1) failMesh(path, "more than one 'face' element");

    MeshPart part;
    part.name = std::filesystem::path(path).stem().string();
    part.sourceFile = path;
    std::vector<glm::vec2> vertexUv;
    std::vector<int32_t> texNumber;
    bool anyFaceTexcoords = false;
    const std::string_view body = std::string_view(data).substr(header.bodyOffset);
    if (header.format == PlyFormat::Ascii) {
        AsciiSource src(body, header.bodyFirstLine, path);
        readBody(src, header.elements, path, part, vertexUv, anyFaceTexcoords, texNumber);
    } else {
        BinarySource src(body, header.format == PlyFormat::BinaryBig, path);
        readBody(src, header.elements, path, part, vertexUv, anyFaceTexcoords, texNumber);
    }
    if (part.triangles.empty()) failMesh(path, "no faces");

    if (!anyFaceTexcoords && !vertexUv.empty()) {
        part.cornerTexcoords.reserve(3 * part.triangles.size());
        for (const auto& t : part.triangles)
            for (int k = 0; k < 3; ++k)
                part.cornerTexcoords.push_back(vertexUv[t[k]]);
    }
    for (const auto& c : part.cornerTexcoords)
        if (!std::isfinite(c.x) || !std::isfinite(c.y))
            failMesh(path, "a texture coordinate is NaN or infinite");

    if (!header.textureFiles.empty() && !part.cornerTexcoords.empty()) {
        const std::filesystem::path baseDir = std::filesystem::path(path).parent_path();
        for (size_t i = 0; i < header.textureFiles.size(); ++i) {
            Material m;
            m.name = header.textureFiles[i];
            part.materials.push_back(m);
            attachTexture(part, int(i), header.textureFiles[i], baseDir,
                          "PLY header 'comment TextureFile'", TextureWrap::Repeat, options);
        }
        part.faceMaterial.resize(part.triangles.size());
        const bool hasTexNumber =
            std::any_of(texNumber.begin(), texNumber.end(), [](int32_t t) { return t >= 0; });
        for (size_t f = 0; f < part.triangles.size(); ++f) {
            const int32_t t = hasTexNumber ? texNumber[f] : 0;
            if (t >= int32_t(part.materials.size()))
                failMesh(path, "a face has texnumber " + std::to_string(t) +
                                   ", but the header "
                                   "names " +
                                   std::to_string(part.materials.size()) + " TextureFile(s)");
            part.faceMaterial[f] = t;
        }
    } else if (!header.textureFiles.empty()) {
        logWarning("read mesh: " + path +
                   ": the header names a TextureFile but the faces have "
                   "no texture coordinates; the texture is not used");
    }
    return part;
}

} // namespace detail
} // namespace metamer
