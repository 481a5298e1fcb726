/// @file MeshReader.h
/// @brief Reading mesh files: the reader plugin interface and the dispatcher by extension.
///
/// Readers are plugins (plugins/readers/<name>/) registered by name; each lists the file
/// extensions it reads. readMesh() picks the reader from the file's extension (case-insensitive).
/// Every reader validates what it returns with validateMesh(), so the voxelizer may assume
/// finite coordinates, in-range indices and at least one triangle.
#pragma once

#include <metamer/core/Registry.h>
#include <metamer/io/Mesh.h>

#include <glm/vec4.hpp>

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace metamer {

/// Options every reader honours.
struct MeshReadOptions {
    /// glTF: one part per mesh primitive group (true) or the whole file as one part (false).
    /// OBJ/PLY/OFF/STL always give one part per file.
    bool splitParts = true;
    /// A texture that a material names but that does not exist or cannot be read: with no value
    /// this is an error (InputError naming the mesh and the texture); with a value, the texture
    /// is dropped and this RGBA is used in its place (multiplied by the material's factor).
    std::optional<glm::vec4> missingTextureColor;
};

/// A mesh file reader.
class MeshReader {
public:
    virtual ~MeshReader() = default;
    /// Lower-case extensions without the dot, e.g. {"obj"}.
    virtual std::vector<std::string> extensions() const = 0;
    /// Reads path; throws InputError naming the file and the problem.
    virtual std::vector<MeshPart> read(const std::string& path,
                                       const MeshReadOptions& options) const = 0;
};

using MeshReaderRegistry = Registry<MeshReader>;

/// Reads a mesh file with the reader registered for its extension. Throws InputError for a
/// missing file, an unknown extension, or whatever the reader refuses.
std::vector<MeshPart> readMesh(const std::string& path, const MeshReadOptions& options = {});

/// Whether some reader is registered for the file's extension (case-insensitive; ".wrl.gz"
/// counts as the extension "wrl.gz").
bool hasMeshExtension(const std::string& path);

/// Throws InputError (naming part.sourceFile) unless the part has at least one triangle, all
/// positions finite, all indices in range, attribute arrays of the right length, colours and
/// texcoords finite, and material / texture indices in range.
void validateMesh(const MeshPart& part);

} // namespace metamer
