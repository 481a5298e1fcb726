// Mesh reader "openmesh": the formats OpenMesh reads — Wavefront OBJ (+MTL), Stanford PLY
// (ASCII and binary), OFF and STL (ASCII and binary) — one MeshPart per file.
//
// The parsers are our own (ObjReader.cc, PlyReader.cc, OffReader.cc, StlReader.cc, each says
// what it reads). OpenMesh 9's readers were probed first on every third-party mesh
// of the shared data set and on damaged files; they read the well-formed geometry and
// colours right, but (details in each parser's comment):
//  - they fail the features we need: fuze.ply's per-face texcoord lists, several materials
//    per OBJ with their Kd and d, `map_Kd .\name.jpg`;
//  - they are not safe on hostile input: a large OFF header count loops for minutes, a huge
//    face aborts the process with bad_alloc, truncated ASCII PLY/OFF/STL and binary STL
//    report success with invented or missing faces, `v nan 0 0` drops a vertex and shifts
//    every later index, out-of-range indices are only warnings;
//  - they cannot give the line numbers our messages promise (core/Error.h).
// Supplementing them would have meant re-parsing every file to check them, so each format is
// parsed once, strictly. tests/io/TestMeshReaders.cc keeps OpenMesh as the oracle: on the
// real files both must agree on every vertex, face and colour.
#include "ReaderSupport.h"

#include <metamer/io/MeshReader.h>

#include <algorithm>
#include <cctype>
#include <filesystem>

namespace metamer {
namespace {

class OpenMeshFormatsReader final : public MeshReader {
public:
    std::vector<std::string> extensions() const override { return {"obj", "ply", "off", "stl"}; }

    std::vector<MeshPart> read(const std::string& path,
                               const MeshReadOptions& options) const override {
        std::string ext = std::filesystem::path(path).extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(),
                       [](unsigned char c) { return char(std::tolower(c)); });
        MeshPart part;
        if (ext == ".obj")
            part = detail::readObjFile(path, options);
        else if (ext == ".ply")
            part = detail::readPlyFile(path, options);
        else if (ext == ".off")
            part = detail::readOffFile(path, options);
        else if (ext == ".stl")
            part = detail::readStlFile(path, options);
        else
            throw InputError("read mesh: " + path + ": the openmesh reader does not read '" + ext +
                             "' files");
        validateMesh(part);
        std::vector<MeshPart> parts;
        parts.push_back(std::move(part));
        return parts;
    }
};

const Registrar<MeshReaderRegistry> sRegister("openmesh", [] {
    return std::make_unique<OpenMeshFormatsReader>();
});

} // namespace
} // namespace metamer
