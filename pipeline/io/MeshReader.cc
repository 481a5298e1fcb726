#include <metamer/io/MeshReader.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>

namespace metamer {

namespace fs = std::filesystem;

namespace {
std::string lowerExtension(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    // A compressed file keeps the extension of what it holds: "scene.wrl.gz" → "wrl.gz".
    if (ext == "gz") {
        std::string inner = fs::path(path).stem().extension().string();
        std::transform(inner.begin(), inner.end(), inner.begin(),
                       [](unsigned char c) { return char(std::tolower(c)); });
        if (!inner.empty()) ext = inner.substr(1) + ".gz";
    }
    return ext;
}

bool finite(const glm::vec4& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z) && std::isfinite(v.w);
}
} // namespace

std::vector<MeshPart> readMesh(const std::string& path, const MeshReadOptions& options) {
    std::error_code ec;
    if (!fs::exists(path, ec)) throw InputError("read mesh: " + path + ": no such file");
    if (fs::is_directory(path, ec))
        throw InputError("read mesh: " + path + ": is a folder, not a mesh file");
    if (fs::file_size(path, ec) == 0) throw InputError("read mesh: " + path + ": file is empty");

    const std::string ext = lowerExtension(path);
    const auto& registry = MeshReaderRegistry::instance();
    std::vector<std::string> known;
    for (const auto& name : registry.names()) {
        const auto reader = registry.create("mesh reader", name);
        const auto exts = reader->extensions();
        known.insert(known.end(), exts.begin(), exts.end());
        if (std::find(exts.begin(), exts.end(), ext) != exts.end()) {
            std::vector<MeshPart> parts = reader->read(path, options);
            if (parts.empty())
                throw InputError("read mesh: " + path + ": the file holds no triangles");
            for (const auto& part : parts)
                validateMesh(part);
            return parts;
        }
    }
    std::sort(known.begin(), known.end());
    std::string list;
    for (const auto& k : known)
        list += (list.empty() ? "." : ", .") + k;
    throw InputError("read mesh: " + path + ": unknown extension '" + ext + "'; Metamer reads " +
                     list);
}

bool hasMeshExtension(const std::string& path) {
    const std::string ext = lowerExtension(path);
    const auto& registry = MeshReaderRegistry::instance();
    for (const auto& name : registry.names()) {
        const auto exts = registry.create("mesh reader", name)->extensions();
        if (std::find(exts.begin(), exts.end(), ext) != exts.end()) return true;
    }
    return false;
}

void validateMesh(const MeshPart& part) {
    const std::string where = "read mesh: " + part.sourceFile +
                              (part.name.empty() ? "" : " (part '" + part.name + "')") + ": ";
    if (part.triangles.empty())
        throw InputError(where + "no faces (a point cloud or an empty mesh cannot be printed)");
    const size_t nv = part.positions.size();
    for (size_t i = 0; i < nv; ++i) {
        const auto& p = part.positions[i];
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
            throw InputError(where + "vertex " + std::to_string(i) +
                             " has a NaN or infinite coordinate");
    }
    for (size_t f = 0; f < part.triangles.size(); ++f) {
        const auto& t = part.triangles[f];
        for (int k = 0; k < 3; ++k)
            if (t[k] >= nv)
                throw InputError(where + "face " + std::to_string(f) + " refers to vertex " +
                                 std::to_string(t[k]) + ", but there are only " +
                                 std::to_string(nv) + " vertices");
    }
    const size_t nf = part.triangles.size();
    if (!part.vertexColors.empty() && part.vertexColors.size() != nv)
        throw InputError(where + "vertex colour count does not match the vertex count");
    if (!part.faceColors.empty() && part.faceColors.size() != nf)
        throw InputError(where + "face colour count does not match the face count");
    if (!part.cornerTexcoords.empty() && part.cornerTexcoords.size() != 3 * nf)
        throw InputError(where + "texture coordinate count does not match 3 per face");
    if (!part.faceMaterial.empty() && part.faceMaterial.size() != nf)
        throw InputError(where + "face material count does not match the face count");
    for (const auto& c : part.vertexColors)
        if (!finite(c)) throw InputError(where + "a vertex colour is NaN or infinite");
    for (const auto& c : part.faceColors)
        if (!finite(c)) throw InputError(where + "a face colour is NaN or infinite");
    for (const auto& uv : part.cornerTexcoords)
        if (!std::isfinite(uv.x) || !std::isfinite(uv.y))
            throw InputError(where + "a texture coordinate is NaN or infinite");
    for (const int m : part.faceMaterial)
        if (m < -1 || m >= int(part.materials.size()))
            throw InputError(where + "a face refers to material " + std::to_string(m) +
                             ", but there are " + std::to_string(part.materials.size()));
    for (const auto& m : part.materials) {
        if (!finite(m.baseColor))
            throw InputError(where + "material '" + m.name + "' has a NaN colour");
        if (m.texture < -1 || m.texture >= int(part.textures.size()))
            throw InputError(where + "material '" + m.name + "' refers to a missing texture");
    }
}

} // namespace metamer
