/// @file Scene.h
/// @brief The scene: which meshes become which objects, with what priority and colour overrides.
///
/// A scene comes from a JSON scene file or from mesh files named on the command line (one object
/// each). Scene file (paths relative to the scene file):
/// @code
/// {"voxel": [x, y, z], "scale": s, "size": mm,
///  "objects": [{"mesh": "a.obj", "name": "skin", "priority": 2,
///               "rgba": [r, g, b, a], "alpha": a, "cmykg": [c, m, y, k, g],
///               "shader": {"type": "plane-cut", ...}}]}
/// @endcode
/// "cmykg" gives raw tonal values C, M, Y, K, γ (0..1 each) that bypass the colour profile:
/// voxelize writes them to the tone grids on that object's surface voxels (docs/formats.md).
/// Unknown keys and wrong types are errors that name the file, the JSON path (objects[1].rgba)
/// and, for a typo, the key that was probably meant.
#pragma once

#include <glm/vec3.hpp>
#include <glm/vec4.hpp>
#include <nlohmann/json.hpp>

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace metamer {

/// A procedural surface shader named in a scene: its registered type and its parameters.
struct ShaderSpec {
    std::string type;
    nlohmann::json params = nlohmann::json::object(); ///< every key but "type"
    std::string where;                                 ///< "scene.json: objects[1].shader"
};

struct SceneObject {
    std::string mesh;                  ///< path to the mesh file (resolved against the scene)
    std::string name;                  ///< object name; empty = derived from the mesh
    std::optional<int> priority;       ///< higher wins where objects overlap
    std::optional<glm::vec4> rgba;     ///< constant RGBA replacing the mesh's colours
    std::optional<float> alpha;        ///< constant A replacing the mesh's (after rgba)
    std::optional<ShaderSpec> shader;  ///< applied last
    /// Raw tonal values C, M, Y, K, γ (0..1) for every surface voxel, bypassing the profile.
    std::optional<std::array<float, 5>> cmykg;
};

struct Scene {
    std::string path;                  ///< the scene file, empty when built from mesh files
    std::optional<glm::dvec3> voxel;   ///< voxel size in mm
    std::optional<double> scale;       ///< mesh units → mm
    std::optional<double> size;        ///< longest side of the print in mm
    std::vector<SceneObject> objects;
};

/// Reads and validates a JSON scene file. Throws InputError.
Scene readScene(const std::string& path);

/// A scene of one object per mesh file.
Scene sceneFromMeshFiles(const std::vector<std::string>& meshes);

/// Whether path names a scene file (extension .json).
bool isSceneFile(const std::string& path);

} // namespace metamer
