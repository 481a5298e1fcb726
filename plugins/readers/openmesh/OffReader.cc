// Object File Format (Geomview OFF), ASCII and BINARY.
//
// Header keyword [ST][C][N]OFF (4OFF and nOFF, other dimensions, are refused), then the
// counts "vertices faces edges" (edges unused), on the keyword's line or the next one.
// Vertex lines: x y z [nx ny nz if N] [r g b [a] if C] [s t if ST]. Face lines:
// n i0 .. i(n-1) [colour], where the colour is absent, one colormap index (ignored, there is
// no colormap) or r g b [a]. Colours are floats 0..1 or integers 0..255 (Geomview): per
// attribute, a file whose colour values are all integers with one above 1 is read as 0..255.
// '#' starts a comment anywhere. ST texture coordinates are kept as corner texcoords; OFF
// names no texture. BINARY: big-endian int32 counts and indices, float32 values, as Geomview
// writes them.
//
// Why not OpenMesh's OFF reader (probed): a header count of 4000000000 makes it loop for
// minutes over the end of the file, a face of 4000000000 vertices aborts with bad_alloc, a
// truncated file is read as success with made-up vertices, and a face index past the vertex
// count is only a warning.
#include "ReaderSupport.h"

#include <cmath>
#include <cstring>

namespace metamer {
namespace detail {

namespace {

struct OffLayout {
    bool st = false, color = false, normal = false, binary = false;
};

bool parseKeyword(std::string_view word, OffLayout& layout, std::string& refusal) {
    if (word.size() < 3 || word.substr(word.size() - 3) != "OFF") return false;
    std::string_view prefix = word.substr(0, word.size() - 3);
    if (prefix.compare(0, 2, "ST") == 0) {
        layout.st = true;
        prefix.remove_prefix(2);
    }
    if (!prefix.empty() && prefix[0] == 'C') {
        layout.color = true;
        prefix.remove_prefix(1);
    }
    if (!prefix.empty() && prefix[0] == 'N') {
        layout.normal = true;
        prefix.remove_prefix(1);
    }
    if (!prefix.empty() && (prefix[0] == '4' || prefix[0] == 'n')) {
        refusal = "'" + std::string(word) + "' (not 3D) is not supported";
        return true;
    }
    return prefix.empty();
}

/// Colours in one attribute, scaled once the whole file has said whether it uses 0..255.
struct ColorColumn {
    std::vector<glm::vec4> values;
    std::vector<bool> hasAlpha;
    bool allIntegers = true;
    float maxValue = 0;

    void add(const std::vector<std::string_view>& tokens, size_t first, size_t count,
             const std::string& path, size_t line) {
        glm::vec4 c(1.0f);
        for (size_t i = 0; i < count; ++i) {
            double v;
            if (!parseNumber(tokens[first + i], v) || !std::isfinite(v) || v < 0)
                failMeshLine(path, line,
                             "'" + std::string(tokens[first + i]) + "' is not a colour value");
            int64_t asInteger;
            allIntegers &= parseInteger(tokens[first + i], asInteger);
            maxValue = std::max(maxValue, float(v));
            c[int(i)] = float(v);
        }
        values.push_back(c);
        hasAlpha.push_back(count == 4);
    }

    /// Returns the colours 0..1; throws if they fit neither convention.
    std::vector<glm::vec4> finish(const std::string& path, const char* what) {
        float divisor = 1.0f;
        if (maxValue > 1.0f) {
            if (!allIntegers || maxValue > 255.0f)
                failMesh(path, std::string(what) + " colours are neither 0..1 nor integers 0..255");
            divisor = 255.0f;
        }
        for (size_t i = 0; i < values.size(); ++i)
            values[i] = glm::vec4(glm::vec3(values[i]) / divisor,
                                  hasAlpha[i] ? values[i].a / divisor : 1.0f);
        return std::move(values);
    }
};

uint32_t readBigEndian32(const std::string& data, size_t& pos, const std::string& path) {
    if (data.size() - pos < 4) failMesh(path, "the file ends early (truncated binary OFF)");
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i)
        v = (v << 8) | static_cast<unsigned char>(data[pos + i]);
    pos += 4;
    return v;
}

float readBigEndianFloat(const std::string& data, size_t& pos, const std::string& path) {
    const uint32_t bits = readBigEndian32(data, pos, path);
    float f;
    std::memcpy(&f, &bits, 4);
    return f;
}

MeshPart readBinaryOff(const std::string& data, size_t pos, const OffLayout& layout,
                       MeshPart part) {
    const std::string& path = part.sourceFile;
    const uint32_t nv = readBigEndian32(data, pos, path);
    const uint32_t nf = readBigEndian32(data, pos, path);
    readBigEndian32(data, pos, path); // edges
    const size_t perVertex =
        3 + (layout.normal ? 3 : 0) + (layout.color ? 4 : 0) + (layout.st ? 2 : 0);
    if (uint64_t(nv) * perVertex * 4 + uint64_t(nf) * 8 > data.size() - pos)
        failMesh(path, "the header says " + std::to_string(nv) + " vertices and " +
                           std::to_string(nf) + " faces, more than the file holds");
    std::vector<glm::vec2> uv;
    for (uint32_t i = 0; i < nv; ++i) {
        float x[12];
        for (size_t k = 0; k < perVertex; ++k)
            x[k] = readBigEndianFloat(data, pos, path);
        if (!std::isfinite(x[0]) || !std::isfinite(x[1]) || !std::isfinite(x[2]))
            failMesh(path, "vertex " + std::to_string(i) + " has a NaN or infinite coordinate");
        part.positions.emplace_back(x[0], x[1], x[2]);
        size_t k = layout.normal ? 6 : 3;
        if (layout.color) {
            part.vertexColors.emplace_back(x[k], x[k + 1], x[k + 2], x[k + 3]);
            k += 4;
        }
        if (layout.st) uv.emplace_back(x[k], x[k + 1]);
    }
    std::vector<uint32_t> corners;
    for (uint32_t f = 0; f < nf; ++f) {
        const uint32_t n = readBigEndian32(data, pos, path);
        if (n < 3 || uint64_t(n) * 4 > data.size() - pos)
            failMesh(path, "face " + std::to_string(f) + " has " + std::to_string(n) +
                               " vertices (needs 3 or more, within the file)");
        corners.resize(n);
        for (auto& c : corners) {
            c = readBigEndian32(data, pos, path);
            if (c >= nv)
                failMesh(path, "face " + std::to_string(f) + " refers to vertex " +
                                   std::to_string(int32_t(c)) + ", but the file has " +
                                   std::to_string(nv) + " vertices");
        }
        const uint32_t nc = readBigEndian32(data, pos, path);
        if (nc > 4) failMesh(path, "face " + std::to_string(f) + ": bad colour count");
        float c[4] = {1, 1, 1, 1};
        for (uint32_t k = 0; k < nc; ++k)
            c[k] = readBigEndianFloat(data, pos, path);
        const size_t first = part.triangles.size();
        appendFan(part, corners.data(), n);
        if (nc >= 3) {
            part.faceColors.resize(first, glm::vec4(1.0f));
            part.faceColors.insert(part.faceColors.end(), part.triangles.size() - first,
                                   glm::vec4(c[0], c[1], c[2], nc == 4 ? c[3] : 1.0f));
        }
    }
    if (!part.faceColors.empty()) part.faceColors.resize(part.triangles.size(), glm::vec4(1.0f));
    if (!uv.empty())
        for (const auto& t : part.triangles)
            for (int k = 0; k < 3; ++k)
                part.cornerTexcoords.push_back(uv[t[k]]);
    return part;
}

} // namespace

MeshPart readOffFile(const std::string& path, const MeshReadOptions& /*options*/) {
    const std::string data = readWholeFile(path);
    MeshPart part;
    part.name = std::filesystem::path(path).stem().string();
    part.sourceFile = path;

    // The keyword line is checked before the file is read as text: BINARY OFF follows it with
    // raw bytes, and anything else that does not start with the keyword is not OFF at all.
    OffLayout layout;
    std::vector<std::string_view> tokens;
    const size_t keywordEnd = std::min(data.find('\n'), data.size());
    splitTokens(std::string_view(data).substr(0, std::min<size_t>(keywordEnd, 256)), tokens);
    std::string refusal;
    if (tokens.empty() || !parseKeyword(tokens[0], layout, refusal))
        failMesh(path, "not an OFF file (it does not start with OFF, COFF, NOFF, STOFF, ...)");
    if (!refusal.empty()) failMesh(path, refusal);
    if (tokens.size() > 1 && tokens[1] == "BINARY") {
        if (keywordEnd >= data.size()) failMesh(path, "binary OFF without data");
        return readBinaryOff(data, keywordEnd + 1, layout, std::move(part));
    }

    std::string_view line;
    auto nextContentLine = [&](TextLines& source) {
        while (source.next(line)) {
            if (const size_t hash = line.find('#'); hash != std::string_view::npos)
                line = line.substr(0, hash);
            splitTokens(line, tokens);
            if (!tokens.empty()) return true;
        }
        return false;
    };
    size_t countsFrom = 1;

    // Now the whole file, as text.
    TextLines text(data, path);
    nextContentLine(text);
    if (tokens.size() == 1) {
        if (!nextContentLine(text))
            failMesh(path, "the file ends before the vertex and face counts");
        countsFrom = 0;
    }
    if (tokens.size() - countsFrom < 2 || tokens.size() - countsFrom > 3)
        failMeshLine(path, text.lineNumber(), "expected the counts 'vertices faces edges'");
    int64_t nv, nf;
    if (!parseInteger(tokens[countsFrom], nv) || !parseInteger(tokens[countsFrom + 1], nf) ||
        nv < 0 || nf < 0)
        failMeshLine(path, text.lineNumber(), "the vertex and face counts must be integers >= 0");
    // Every vertex and face takes at least a few bytes; refuse counts the file cannot hold
    // before reserving anything.
    if (uint64_t(nv) + uint64_t(nf) > data.size())
        failMeshLine(path, text.lineNumber(),
                     "the header says " + std::to_string(nv) + " vertices and " +
                         std::to_string(nf) + " faces, more than the file's " +
                         std::to_string(data.size()) + " bytes can hold");
    if (nf == 0) failMesh(path, "no faces (a point cloud cannot be printed)");

    part.positions.reserve(size_t(nv));
    ColorColumn vertexColors, faceColors;
    std::vector<glm::vec2> uv;
    const size_t fixed = 3 + (layout.normal ? 3 : 0) + (layout.st ? 2 : 0);
    for (int64_t i = 0; i < nv; ++i) {
        if (!nextContentLine(text))
            failMesh(path, "the file ends after " + std::to_string(i) + " of " +
                               std::to_string(nv) + " vertices");
        const size_t colorCount = tokens.size() - std::min(tokens.size(), fixed);
        if (tokens.size() < fixed ||
            (layout.color ? colorCount != 3 && colorCount != 4 : colorCount != 0))
            failMeshLine(path, text.lineNumber(),
                         "a vertex line has " + std::to_string(tokens.size()) +
                             " values; this OFF variant expects " + std::to_string(fixed) +
                             (layout.color ? " plus 3 or 4 colour values" : ""));
        double x[3];
        for (int k = 0; k < 3; ++k)
            if (!parseNumber(tokens[k], x[k]) || !std::isfinite(x[k]))
                failMeshLine(path, text.lineNumber(),
                             "'" + std::string(tokens[k]) + "' is not a finite number");
        part.positions.emplace_back(x[0], x[1], x[2]);
        size_t k = layout.normal ? 6 : 3;
        if (layout.color) {
            vertexColors.add(tokens, k, colorCount, path, text.lineNumber());
            k += colorCount;
        }
        if (layout.st) {
            double s, t;
            if (!parseNumber(tokens[k], s) || !parseNumber(tokens[k + 1], t))
                failMeshLine(path, text.lineNumber(), "bad texture coordinate");
            uv.emplace_back(float(s), float(t));
        }
    }

    std::vector<uint32_t> corners;
    std::vector<size_t> faceColorTriangle; // first triangle of each coloured face
    std::vector<size_t> faceColorCount;
    for (int64_t f = 0; f < nf; ++f) {
        if (!nextContentLine(text))
            failMesh(path, "the file ends after " + std::to_string(f) + " of " +
                               std::to_string(nf) + " faces");
        int64_t n;
        if (!parseInteger(tokens[0], n) || n < 3)
            failMeshLine(path, text.lineNumber(), "a face needs a vertex count of 3 or more");
        if (uint64_t(n) + 1 > tokens.size())
            failMeshLine(path, text.lineNumber(),
                         "the face announces " + std::to_string(n) + " vertices but lists " +
                             std::to_string(tokens.size() - 1) + " values");
        corners.clear();
        for (int64_t k = 1; k <= n; ++k) {
            int64_t index;
            if (!parseInteger(tokens[size_t(k)], index))
                failMeshLine(path, text.lineNumber(),
                             "'" + std::string(tokens[size_t(k)]) + "' is not a vertex index");
            if (index < 0 || index >= nv)
                failMeshLine(path, text.lineNumber(),
                             "face refers to vertex " + std::to_string(index) +
                                 ", but the file has " + std::to_string(nv) + " vertices");
            corners.push_back(uint32_t(index));
        }
        const size_t colorCount = tokens.size() - size_t(n) - 1;
        const size_t first = part.triangles.size();
        appendFan(part, corners.data(), corners.size());
        if (colorCount == 3 || colorCount == 4) {
            faceColors.add(tokens, size_t(n) + 1, colorCount, path, text.lineNumber());
            faceColorTriangle.push_back(first);
            faceColorCount.push_back(part.triangles.size() - first);
        } else if (colorCount > 1) {
            failMeshLine(path, text.lineNumber(),
                         "a face colour needs 1 (colormap index), 3 or 4 values; found " +
                             std::to_string(colorCount));
        }
    }

    if (!vertexColors.values.empty()) part.vertexColors = vertexColors.finish(path, "vertex");
    if (!faceColors.values.empty()) {
        const std::vector<glm::vec4> colors = faceColors.finish(path, "face");
        part.faceColors.assign(part.triangles.size(), glm::vec4(1.0f));
        for (size_t i = 0; i < colors.size(); ++i)
            for (size_t k = 0; k < faceColorCount[i]; ++k)
                part.faceColors[faceColorTriangle[i] + k] = colors[i];
    }
    if (!uv.empty())
        for (const auto& t : part.triangles)
            for (int k = 0; k < 3; ++k)
                part.cornerTexcoords.push_back(uv[t[k]]);
    return part;
}

} // namespace detail
} // namespace metamer
