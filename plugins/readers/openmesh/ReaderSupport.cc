#include "ReaderSupport.h"

#include <metamer/core/Log.h>
#include <metamer/io/TextureSampler.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <fstream>
#include <sstream>

namespace metamer {
namespace detail {

namespace fs = std::filesystem;

std::string readWholeFile(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) failMesh(path, "cannot open the file");
    std::ostringstream buffer;
    buffer << in.rdbuf();
    if (in.bad()) failMesh(path, "read error");
    return std::move(buffer).str();
}

void failMesh(const std::string& path, const std::string& what) {
    throw InputError("read mesh: " + path + ": " + what);
}

void failMeshLine(const std::string& path, size_t line, const std::string& what) {
    throw InputError("read mesh: " + path + ": line " + std::to_string(line) + ": " + what);
}

bool parseNumber(std::string_view token, double& out) {
    if (!token.empty() && token[0] == '+') token.remove_prefix(1);
    if (token.empty()) return false;
    const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), out);
    return ec == std::errc() && end == token.data() + token.size();
}

bool parseInteger(std::string_view token, int64_t& out) {
    if (!token.empty() && token[0] == '+') token.remove_prefix(1);
    if (token.empty()) return false;
    const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), out);
    return ec == std::errc() && end == token.data() + token.size();
}

namespace {
bool isSpace(char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
}
} // namespace

void splitTokens(std::string_view line, std::vector<std::string_view>& tokens) {
    tokens.clear();
    size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && isSpace(line[i]))
            ++i;
        const size_t start = i;
        while (i < line.size() && !isSpace(line[i]))
            ++i;
        if (i > start) tokens.push_back(line.substr(start, i - start));
    }
}

std::string_view trim(std::string_view s) {
    while (!s.empty() && isSpace(s.front()))
        s.remove_prefix(1);
    while (!s.empty() && isSpace(s.back()))
        s.remove_suffix(1);
    return s;
}

bool equalsNoCase(std::string_view a, std::string_view b) {
    if (a.size() != b.size()) return false;
    for (size_t i = 0; i < a.size(); ++i)
        if (std::tolower(static_cast<unsigned char>(a[i])) !=
            std::tolower(static_cast<unsigned char>(b[i])))
            return false;
    return true;
}

bool TextLines::next(std::string_view& line) {
    if (mPos >= mText.size()) return false;
    const size_t end = std::min(mText.find('\n', mPos), mText.size());
    line = mText.substr(mPos, end - mPos);
    mPos = end + 1;
    ++mLine;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    for (const char c : line) {
        const auto u = static_cast<unsigned char>(c);
        // Tab, form feed, vertical tab and DOS's end-of-file mark (^Z) occur in real text
        // files; any other control byte means the file is binary, i.e. not this format.
        if ((u < 0x20 && c != '\t' && c != '\f' && c != '\v' && c != '\r' && u != 0x1a) ||
            u == 0x7f)
            failMeshLine(mPath, mLine,
                         "binary data (byte " + std::to_string(u) +
                             ") in a text format; the file is damaged or not this format");
    }
    return true;
}

std::optional<fs::path> findReferencedFile(const fs::path& baseDir,
                                           const std::string& nameAsWritten, fs::path* tried) {
    std::string name = nameAsWritten;
    std::replace(name.begin(), name.end(), '\\', '/');
    // "C:/textures/a.png" is absolute only on Windows; here only the file name can help.
    const bool windowsDrive = name.size() > 2 &&
                              std::isalpha(static_cast<unsigned char>(name[0])) && name[1] == ':' &&
                              name[2] == '/';
    const fs::path written(name);
    const fs::path first = written.is_absolute() || windowsDrive ? written : baseDir / written;
    if (tried) *tried = first;
    std::error_code ec;
    if (!windowsDrive && fs::is_regular_file(first, ec)) return first;

    const fs::path fileName = written.filename();
    if (fileName.empty()) return std::nullopt;
    const fs::path bare = baseDir / fileName;
    if (fs::is_regular_file(bare, ec)) return bare;

    const std::string wanted = fileName.string();
    for (fs::directory_iterator it(baseDir.empty() ? fs::path(".") : baseDir, ec), end;
         !ec && it != end; it.increment(ec)) {
        if (equalsNoCase(it->path().filename().string(), wanted) &&
            fs::is_regular_file(it->path(), ec))
            return it->path();
    }
    return std::nullopt;
}

void attachTexture(MeshPart& part, int materialIndex, const std::string& nameAsWritten,
                   const fs::path& baseDir, const std::string& namedBy, TextureWrap wrap,
                   const MeshReadOptions& options) {
    Material& material = part.materials.at(size_t(materialIndex));
    fs::path tried;
    const auto found = findReferencedFile(baseDir, nameAsWritten, &tried);
    std::string problem;
    TextureRef ref;
    if (!found) {
        problem = "texture '" + nameAsWritten + "' (" + namedBy + ") not found; looked for '" +
                  tried.string() + "'";
    } else {
        ref.path = found->string();
        ref.wrapS = ref.wrapT = wrap;
        ref.flipV = false; // OBJ and PLY: v = 0 is the image's bottom row
        try {
            // Opening reads the header only; it proves the file is an image OpenImageIO reads,
            // so that a broken texture is reported here, with the mesh, and not mid-voxelization.
            TextureSampler probe(/*cacheMegabytes=*/4);
            probe.open(ref, "read mesh: " + part.sourceFile);
        } catch (const InputError& e) {
            problem = std::string(e.what()) + " (" + namedBy + ")";
        }
    }
    if (!problem.empty()) {
        if (!options.missingTextureColor) {
            if (!found) failMesh(part.sourceFile, problem);
            throw InputError(problem);
        }
        logWarning("read mesh: " + part.sourceFile + ": " + problem +
                   "; using the missing-texture colour instead");
        material.texture = -1;
        material.baseColor *= *options.missingTextureColor;
        return;
    }
    for (size_t i = 0; i < part.textures.size(); ++i) {
        const TextureRef& t = part.textures[i];
        if (t.path == ref.path && t.wrapS == ref.wrapS && t.wrapT == ref.wrapT &&
            t.flipV == ref.flipV) {
            material.texture = int(i);
            return;
        }
    }
    part.textures.push_back(ref);
    material.texture = int(part.textures.size() - 1);
}

} // namespace detail
} // namespace metamer
