/// @file ReaderSupport.h
/// @brief Internals shared by the OBJ, PLY, OFF and STL parsers of the "openmesh" reader:
/// error messages, strict number parsing, text lines, and texture files named by a mesh.
///
/// Every parser here follows the same rules:
///  - errors are InputError("read mesh: FILE[: line N]: what is wrong"), thrown before any
///    allocation that the file's own numbers ask for is made (counts are checked against the
///    bytes that are left), so hostile files cannot make us hang, crash or allocate wildly;
///  - numbers must be whole tokens (no "1.5abc"), coordinates finite;
///  - polygons are fan-triangulated (0, k, k+1), keeping every attribute aligned.
#pragma once

#include <metamer/core/Error.h>
#include <metamer/io/Mesh.h>
#include <metamer/io/MeshReader.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace metamer {
namespace detail {

/// The whole file as bytes; throws InputError if it cannot be read.
std::string readWholeFile(const std::string& path);

/// Throws InputError("read mesh: path: what").
[[noreturn]] void failMesh(const std::string& path, const std::string& what);
/// Throws InputError("read mesh: path: line N: what").
[[noreturn]] void failMeshLine(const std::string& path, size_t line, const std::string& what);

/// Parses a whole token as a decimal floating-point number (leading '+' allowed, "nan" and
/// "inf" accepted so that the caller can name them). False if the token is not a number.
bool parseNumber(std::string_view token, double& out);
/// Parses a whole token as a decimal integer. False if not an integer or out of int64 range.
bool parseInteger(std::string_view token, int64_t& out);

/// Splits at spaces and tabs (and other ASCII whitespace), dropping empty pieces.
void splitTokens(std::string_view line, std::vector<std::string_view>& tokens);
/// Without leading and trailing ASCII whitespace.
std::string_view trim(std::string_view s);
/// ASCII case-insensitive equality.
bool equalsNoCase(std::string_view a, std::string_view b);

/// Iterates the lines of a text file (LF or CRLF), numbering them from 1, and rejects binary
/// data: a text format that holds NUL or other control bytes is not the format it claims.
class TextLines {
public:
    TextLines(std::string_view text, const std::string& path) : mText(text), mPath(path) {}
    /// Next line without its terminator; false at the end.
    bool next(std::string_view& line);
    /// Number of the line last returned (1-based).
    size_t lineNumber() const { return mLine; }

private:
    std::string_view mText;
    const std::string& mPath;
    size_t mPos = 0;
    size_t mLine = 0;
};

/// Looks for a file that a mesh or material file names, relative to baseDir: the name as
/// written (Windows '\' separators read as '/'), then, if that is absent, the bare file name
/// in baseDir (exporters often keep the absolute path of the author's machine), then a
/// case-insensitive match of that name in baseDir (files made on case-insensitive systems).
/// Returns the path found, or nothing; `tried` is set to the first candidate, for messages.
std::optional<std::filesystem::path> findReferencedFile(const std::filesystem::path& baseDir,
                                                        const std::string& nameAsWritten,
                                                        std::filesystem::path* tried = nullptr);

/// Adds the texture that material `materialIndex` of part samples, found from nameAsWritten
/// relative to baseDir; `namedBy` says where the name came from ("fuze.obj.mtl line 11"),
/// for the message. A texture that is missing or that OpenImageIO cannot read is an
/// InputError naming the mesh and the texture, unless options.missingTextureColor is set:
/// then the texture is dropped and the material's baseColor is multiplied by that colour.
/// Textures with the same resolved path and wrap modes are shared.
void attachTexture(MeshPart& part, int materialIndex, const std::string& nameAsWritten,
                   const std::filesystem::path& baseDir, const std::string& namedBy,
                   TextureWrap wrap, const MeshReadOptions& options);

/// Appends the fan triangulation of one polygon (n >= 3 corners) to part.triangles.
inline void appendFan(MeshPart& part, const uint32_t* corners, size_t n) {
    for (size_t k = 1; k + 1 < n; ++k)
        part.triangles.emplace_back(corners[0], corners[k], corners[k + 1]);
}

/// Format readers; each returns one part named after the file and throws InputError.
MeshPart readObjFile(const std::string& path, const MeshReadOptions& options);
MeshPart readPlyFile(const std::string& path, const MeshReadOptions& options);
MeshPart readOffFile(const std::string& path, const MeshReadOptions& options);
MeshPart readStlFile(const std::string& path, const MeshReadOptions& options);

} // namespace detail
} // namespace metamer
