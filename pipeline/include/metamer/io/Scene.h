/// @file Scene.h
/// @brief The scene: which meshes become which objects, with what priority and colour overrides.
///
/// A scene comes from a JSON scene file or from mesh files named on the command line (one object
/// each). Scene file (paths relative to the scene file):
/// @code
/// {"voxel": [x, y, z], "scale": s, "size": mm,
///  "objects": [{"mesh": "a.obj", "name": "skin", "priority": 2,
///               "rgba": [r, g, b, a], "alpha": a, "cmykg": [c, m, y, k, g],
///               "shader": {"type": "plane-cut", ...},
///               "transform": {"translate": [x, y, z], "rotate": [rx, ry, rz], "scale": s},
///               "shader_box": [[x0, y0, z0], [x1, y1, z1]]}]}
/// @endcode
/// "cmykg" gives raw tonal values C, M, Y, K, γ (0..1 each) that bypass the colour profile:
/// voxelize writes them to the tone grids on that object's surface voxels (docs/formats.md).
/// Unknown keys and wrong types are errors that name the file, the JSON path (objects[1].rgba)
/// and, for a typo, the key that was probably meant.
///
/// "transform" places one object (ObjectTransform): in scene units, before the scene-wide
/// "scale" or "size" — so `size` fits the print as placed, and a scene of placed copies prints
/// with "scale" 1 at their real size in mm.
#pragma once

#include <glm/mat4x4.hpp>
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
    std::string where;                                ///< "scene.json: objects[1].shader"
};

/// Where one scene object goes: an affine map from the mesh's coordinates (glTF metres already
/// × 1000, so that one scene unit is one mm at scale 1) to the scene's. Either the parts
///   p' = T · Rz · Ry · Rx · S · p
/// — scale first (per axis, > 0), then rotate about the fixed x axis, then y, then z (degrees,
/// right-handed: positive turns y towards z, z towards x, x towards y), then translate — or
/// one affine matrix. A matrix with a negative determinant mirrors: the loaded triangles'
/// winding is reversed so that they stay counter-clockwise seen from outside.
struct ObjectTransform {
    std::optional<glm::dvec3> translate; ///< scene units
    std::optional<glm::dvec3> rotate;    ///< degrees about x, then y, then z (fixed axes)
    std::optional<glm::dvec3> scale;     ///< per axis, each > 0 (a number s in the file: s, s, s)
    /// Affine, row-major in the file ("matrix": 16 numbers or 4 rows of 4, last row 0 0 0 1),
    /// not singular; exclusive with the three above.
    std::optional<glm::dmat4> matrix;
};

/// The transform as one matrix (glm: column-major, acting on column vectors). Rotations by
/// multiples of 90° are exact (their sines and cosines are exactly 0 and ±1).
glm::dmat4 transformMatrix(const ObjectTransform& transform);

struct SceneObject {
    std::string mesh;                 ///< path to the mesh file (resolved against the scene)
    std::string name;                 ///< object name; empty = derived from the mesh
    std::optional<int> priority;      ///< higher wins where objects overlap
    std::optional<glm::vec4> rgba;    ///< constant RGBA replacing the mesh's colours
    std::optional<float> alpha;       ///< constant A replacing the mesh's (after rgba)
    std::optional<ShaderSpec> shader; ///< applied last
    /// Raw tonal values C, M, Y, K, γ (0..1) for every surface voxel, bypassing the profile.
    std::optional<std::array<float, 5>> cmykg;
    std::optional<ObjectTransform> transform; ///< placement in scene units (before scale/size)
    /// Where its shader's normalised print coordinates run 0..1: this box (scene units, as
    /// placed; low and high corner) instead of the whole print's bounding box, so that a scene
    /// copied into a tray shades each copy as it shaded the scene alone. Needs a shader.
    std::optional<std::array<glm::dvec3, 2>> shaderBox;
};

struct Scene {
    std::string path;                ///< the scene file, empty when built from mesh files
    std::optional<glm::dvec3> voxel; ///< voxel size in mm
    std::optional<double> scale;     ///< mesh units → mm
    std::optional<double> size;      ///< longest side of the print in mm
    std::vector<SceneObject> objects;
};

/// Reads and validates a JSON scene file. Throws InputError.
Scene readScene(const std::string& path);

/// The scene as the JSON text readScene() reads back to an equal Scene (one object per line,
/// same bytes for the same scene). Mesh paths are written relative to `folder` (the folder the
/// file will be in) when both lie in one folder below the root, else absolute; shader "where"
/// is not written.
std::string sceneJson(const Scene& scene, const std::string& folder);

/// Writes sceneJson(scene, path's folder) to path atomically (complete or not at all). Throws
/// Error when the file cannot be written.
void writeScene(const std::string& path, const Scene& scene);

/// A scene of one object per mesh file.
Scene sceneFromMeshFiles(const std::vector<std::string>& meshes);

/// Whether path names a scene file (extension .json).
bool isSceneFile(const std::string& path);

} // namespace metamer
