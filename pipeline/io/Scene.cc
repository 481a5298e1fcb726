// Scene files: strict reading of the JSON documented in Scene.h. Every error names the scene file
// and the JSON path of the offending value (objects[1].rgba), and an unknown key is reported with
// the key that was probably meant, because a silently ignored typo ("prority") prints the wrong
// object on top.
#include <metamer/io/Scene.h>

#include <metamer/core/Error.h>
#include <metamer/core/Registry.h>
#include <metamer/io/SurfaceShader.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

namespace metamer {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::vector<std::string> sTopKeys = {"voxel", "scale", "size", "objects"};
const std::vector<std::string> sObjectKeys = {"mesh",  "name",   "priority", "rgba",
                                              "alpha", "shader", "cmykg"};

/// Reports errors as "read scene: <file>: <json path>: <what>".
class SceneErrors {
public:
    explicit SceneErrors(std::string file) : mFile(std::move(file)) {}

    [[noreturn]] void fail(const std::string& jsonPath, const std::string& what) const {
        throw InputError("read scene: " + mFile + ": " + (jsonPath.empty() ? "" : jsonPath + ": ") +
                         what);
    }

    const std::string& file() const { return mFile; }

private:
    std::string mFile;
};

std::string join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
}

void checkKeys(const json& object, const std::vector<std::string>& known,
               const std::string& jsonPath, const SceneErrors& errors) {
    for (auto it = object.begin(); it != object.end(); ++it) {
        if (std::find(known.begin(), known.end(), it.key()) == known.end())
            errors.fail(jsonPath, "unknown key '" + it.key() + "'" + didYouMean(it.key(), known));
    }
}

bool isFiniteNumber(const json& v) {
    return v.is_number() && std::isfinite(v.get<double>());
}

double positiveNumber(const json& v, const std::string& jsonPath, const SceneErrors& errors) {
    if (!isFiniteNumber(v) || !(v.get<double>() > 0.0))
        errors.fail(jsonPath, "expected a positive finite number");
    return v.get<double>();
}

bool isUnitNumber(const json& v) {
    return v.is_number() && v.get<double>() >= 0.0 && v.get<double>() <= 1.0;
}

/// An integer: a JSON integer, or a number with no fractional part (2.0), in int's range.
int integer(const json& v, const std::string& jsonPath, const SceneErrors& errors) {
    const double lo = double(std::numeric_limits<int>::min());
    const double hi = double(std::numeric_limits<int>::max());
    if (!isFiniteNumber(v) || std::floor(v.get<double>()) != v.get<double>() ||
        v.get<double>() < lo || v.get<double>() > hi)
        errors.fail(jsonPath, "expected an integer");
    return v.is_number_float() ? int(v.get<double>()) : v.get<int>();
}

/// 1-based line and column of the character at 0-based index in text.
std::string lineColumn(const std::string& text, size_t index) {
    index = std::min(index, text.size());
    size_t line = 1, lineStart = 0;
    for (size_t i = 0; i < index; ++i) {
        if (text[i] == '\n') {
            ++line;
            lineStart = i + 1;
        }
    }
    return "line " + std::to_string(line) + ", column " + std::to_string(index - lineStart + 1);
}

/// nlohmann's message without its "[json.exception.out_of_range.406] " prefix.
std::string withoutExceptionId(const std::string& what) {
    const size_t end = what.find("] ");
    const bool prefixed = what.rfind("[json.exception", 0) == 0 && end != std::string::npos;
    return prefixed ? what.substr(end + 2) : what;
}

/// nlohmann's message without its "[json.exception.parse_error.101] parse error at line 1,
/// column 2: " prefix, whose position we replace by our own.
std::string parseErrorReason(const std::string& what) {
    const size_t at = what.find("parse error");
    if (at == std::string::npos) return what;
    const size_t colon = what.find(": ", at);
    return colon == std::string::npos ? what : what.substr(colon + 2);
}

/// Tracks where the parser is (as a JSON path) so that a key given twice in one object, which
/// nlohmann would silently resolve to the last value, is reported.
class DuplicateKeyCheck {
public:
    explicit DuplicateKeyCheck(const SceneErrors& errors) : mErrors(errors) {}

    bool operator()(int /*depth*/, json::parse_event_t event, json& parsed) {
        switch (event) {
        case json::parse_event_t::object_start:
            push(/*isArray=*/false);
            break;
        case json::parse_event_t::array_start:
            push(/*isArray=*/true);
            break;
        case json::parse_event_t::object_end:
        case json::parse_event_t::array_end:
            mFrames.pop_back();
            break;
        case json::parse_event_t::value:
            startElement();
            break;
        case json::parse_event_t::key: {
            Frame& frame = mFrames.back();
            frame.key = parsed.get<std::string>();
            if (!frame.keys.insert(frame.key).second)
                mErrors.fail(path(), "key '" + frame.key + "' appears twice");
            break;
        }
        }
        return true;
    }

private:
    struct Frame {
        bool isArray = false;
        long index = -1; ///< arrays: the element being read
        std::string key; ///< objects: the key being read
        std::set<std::string> keys;
        std::string segment; ///< this container's part of the path: "objects", "[1]"
    };

    /// Returns the path segment of the element that starts now.
    std::string startElement() {
        if (mFrames.empty()) return "";
        Frame& parent = mFrames.back();
        if (parent.isArray) return "[" + std::to_string(++parent.index) + "]";
        return (mFrames.size() == 1 ? "" : ".") + parent.key;
    }

    void push(bool isArray) {
        Frame frame;
        frame.isArray = isArray;
        frame.segment = startElement();
        mFrames.push_back(std::move(frame));
    }

    std::string path() const {
        std::string out;
        for (const auto& f : mFrames)
            out += f.segment;
        return out;
    }

    const SceneErrors& mErrors;
    std::vector<Frame> mFrames;
};

json parseSceneText(const std::string& text, const SceneErrors& errors) {
    if (std::all_of(text.begin(), text.end(), [](unsigned char c) { return std::isspace(c); }))
        errors.fail("", "the file is empty (expected a JSON object with \"objects\")");
    DuplicateKeyCheck check(errors);
    try {
        return json::parse(text, std::ref(check));
    } catch (const json::parse_error& e) {
        // e.byte counts the characters read, the offending one included.
        const size_t index = e.byte == 0 ? 0 : e.byte - 1;
        errors.fail(lineColumn(text, index), "invalid JSON: " + parseErrorReason(e.what()));
    } catch (const json::exception& e) {
        // E.g. "number overflow parsing '1e999'", which comes without a position.
        errors.fail("", "invalid JSON: " + withoutExceptionId(e.what()));
    }
}

ShaderSpec readShader(const json& v, const std::string& jsonPath, const SceneErrors& errors) {
    if (!v.is_object())
        errors.fail(jsonPath, "expected an object with a string \"type\" naming the shader");
    const auto& registry = SurfaceShaderRegistry::instance();
    std::string known;
    for (const auto& n : registry.names())
        known += (known.empty() ? "" : ", ") + n;
    if (!v.contains("type"))
        errors.fail(jsonPath, "missing \"type\" (the shader's name; known: " + known + ")");
    if (!v.at("type").is_string())
        errors.fail(join(jsonPath, "type"),
                    "expected a string naming the shader (known: " + known + ")");
    ShaderSpec spec;
    spec.type = v.at("type").get<std::string>();
    if (!registry.contains(spec.type))
        errors.fail(join(jsonPath, "type"), "unknown shader '" + spec.type + "'" +
                                                didYouMean(spec.type, registry.names()) +
                                                "; known: " + known);
    spec.params = v;
    spec.params.erase("type");
    spec.where = errors.file() + ": " + jsonPath;
    // Construct once now so that a bad parameter is reported when the scene is read, not after
    // minutes of voxelization.
    try {
        registry.create("shader", spec.type, spec.params, spec.where);
    } catch (const InputError& e) {
        throw InputError(std::string("read scene: ") + e.what());
    }
    return spec;
}

SceneObject readObject(const json& v, const std::string& jsonPath, const fs::path& sceneDir,
                       const SceneErrors& errors) {
    if (!v.is_object()) errors.fail(jsonPath, "expected an object with a \"mesh\"");
    checkKeys(v, sObjectKeys, jsonPath, errors);
    SceneObject object;

    if (!v.contains("mesh")) errors.fail(jsonPath, "missing \"mesh\" (the mesh file's path)");
    const json& mesh = v.at("mesh");
    if (!mesh.is_string() || mesh.get<std::string>().empty())
        errors.fail(join(jsonPath, "mesh"), "expected a non-empty string (a mesh file's path)");
    const fs::path given = mesh.get<std::string>();
    const fs::path resolved = given.is_absolute() ? given : (sceneDir / given).lexically_normal();
    std::error_code ec;
    const fs::file_status status = fs::status(resolved, ec);
    if (!fs::exists(status))
        errors.fail(join(jsonPath, "mesh"),
                    "mesh file '" + given.string() + "' not found" +
                        (resolved == given ? "" : " (looked for " + resolved.string() + ")"));
    if (fs::is_directory(status))
        errors.fail(join(jsonPath, "mesh"),
                    "'" + resolved.string() + "' is a folder, not a mesh file");
    object.mesh = resolved.string();

    if (v.contains("name")) {
        if (!v.at("name").is_string()) errors.fail(join(jsonPath, "name"), "expected a string");
        object.name = v.at("name").get<std::string>();
    }
    if (v.contains("priority"))
        object.priority = integer(v.at("priority"), join(jsonPath, "priority"), errors);
    if (v.contains("rgba")) {
        const json& a = v.at("rgba");
        if (!a.is_array() || a.size() != 4 || !std::all_of(a.begin(), a.end(), isUnitNumber))
            errors.fail(join(jsonPath, "rgba"), "expected an array of 4 numbers in [0, 1]");
        object.rgba =
            glm::vec4(a[0].get<float>(), a[1].get<float>(), a[2].get<float>(), a[3].get<float>());
    }
    if (v.contains("alpha")) {
        if (!isUnitNumber(v.at("alpha")))
            errors.fail(join(jsonPath, "alpha"), "expected a number in [0, 1]");
        object.alpha = v.at("alpha").get<float>();
    }
    if (v.contains("cmykg")) {
        const json& a = v.at("cmykg");
        if (!a.is_array() || a.size() != 5 || !std::all_of(a.begin(), a.end(), isUnitNumber))
            errors.fail(join(jsonPath, "cmykg"),
                        "expected an array of 5 numbers in [0, 1] (C, M, Y, K, gamma)");
        std::array<float, 5> tone;
        for (size_t k = 0; k < 5; ++k) tone[k] = a[k].get<float>();
        object.cmykg = tone;
    }
    if (v.contains("shader"))
        object.shader = readShader(v.at("shader"), join(jsonPath, "shader"), errors);
    return object;
}

} // namespace

Scene readScene(const std::string& path) {
    const SceneErrors errors(path);
    std::ifstream in(path, std::ios::binary);
    if (!in) errors.fail("", "cannot open the file");
    std::ostringstream buffer;
    buffer << in.rdbuf();
    if (in.bad()) errors.fail("", "cannot read the file");
    const json root = parseSceneText(buffer.str(), errors);

    if (!root.is_object()) errors.fail("", "expected a JSON object at the top level");
    checkKeys(root, sTopKeys, "", errors);
    Scene scene;
    scene.path = path;

    if (root.contains("voxel")) {
        const json& v = root.at("voxel");
        if (!v.is_array() || v.size() != 3 || !std::all_of(v.begin(), v.end(), [](const json& x) {
                return isFiniteNumber(x) && x.get<double>() > 0;
            }))
            errors.fail("voxel", "expected an array of 3 positive finite numbers (mm)");
        scene.voxel = glm::dvec3(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
    }
    if (root.contains("scale")) scene.scale = positiveNumber(root.at("scale"), "scale", errors);
    if (root.contains("size")) scene.size = positiveNumber(root.at("size"), "size", errors);

    if (!root.contains("objects"))
        errors.fail("", "missing \"objects\" (an array of objects, each with a \"mesh\")");
    const json& objects = root.at("objects");
    if (!objects.is_array() || objects.empty())
        errors.fail("objects", "expected a non-empty array of objects");
    const fs::path sceneDir = fs::path(path).parent_path();
    for (size_t i = 0; i < objects.size(); ++i)
        scene.objects.push_back(
            readObject(objects[i], "objects[" + std::to_string(i) + "]", sceneDir, errors));
    return scene;
}

Scene sceneFromMeshFiles(const std::vector<std::string>& meshes) {
    Scene scene;
    for (const auto& mesh : meshes) {
        SceneObject object;
        object.mesh = mesh;
        object.name = fs::path(mesh).stem().string();
        scene.objects.push_back(std::move(object));
    }
    return scene;
}

bool isSceneFile(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    return ext == ".json";
}

} // namespace metamer
