// Scene files: strict reading of the JSON documented in Scene.h. Every error names the scene file
// and the JSON path of the offending value (objects[1].rgba), and an unknown key is reported with
// the key that was probably meant, because a silently ignored typo ("prority") prints the wrong
// object on top.
#include <metamer/io/Scene.h>

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/core/Registry.h>
#include <metamer/io/SurfaceShader.h>

#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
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
const std::vector<std::string> sObjectKeys = {"mesh",   "name",  "priority",  "rgba",      "alpha",
                                              "shader", "cmykg", "transform", "shader_box"};
const std::vector<std::string> sTransformKeys = {"translate", "rotate", "scale", "matrix"};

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

/// Three finite numbers.
glm::dvec3 finiteTriple(const json& v, const std::string& jsonPath, const std::string& what,
                        const SceneErrors& errors) {
    if (!v.is_array() || v.size() != 3 || !std::all_of(v.begin(), v.end(), isFiniteNumber))
        errors.fail(jsonPath, "expected an array of 3 finite numbers (" + what + ")");
    return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
}

/// The matrix of a "matrix" value: 16 numbers or 4 rows of 4, row-major, affine, not singular.
glm::dmat4 readMatrix(const json& v, const std::string& jsonPath, const SceneErrors& errors) {
    std::vector<double> a;
    if (v.is_array() && v.size() == 16 && std::all_of(v.begin(), v.end(), isFiniteNumber)) {
        for (const auto& x : v)
            a.push_back(x.get<double>());
    } else if (v.is_array() && v.size() == 4 &&
               std::all_of(v.begin(), v.end(), [](const json& row) {
                   return row.is_array() && row.size() == 4 &&
                          std::all_of(row.begin(), row.end(), isFiniteNumber);
               })) {
        for (const auto& row : v)
            for (const auto& x : row)
                a.push_back(x.get<double>());
    } else {
        errors.fail(jsonPath, "expected a 4 × 4 matrix of finite numbers, row-major: 16 numbers "
                              "or 4 rows of 4");
    }
    if (a[12] != 0.0 || a[13] != 0.0 || a[14] != 0.0 || a[15] != 1.0)
        errors.fail(jsonPath, "the last row must be [0, 0, 0, 1]: only affine transforms place "
                              "an object (a projective one would bend its triangles)");
    glm::dmat4 m(1.0);
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c)
            m[c][r] = a[size_t(4 * r + c)];
    // |det| <= the product of the row lengths (Hadamard), so the ratio is 0..1: 1e-12 means the
    // rows are parallel to working precision and the object would collapse to a plane or less.
    const glm::dmat3 linear(m);
    const double det = glm::determinant(linear);
    double bound = 1.0;
    for (int r = 0; r < 3; ++r)
        bound *= std::sqrt(a[size_t(4 * r)] * a[size_t(4 * r)] +
                           a[size_t(4 * r + 1)] * a[size_t(4 * r + 1)] +
                           a[size_t(4 * r + 2)] * a[size_t(4 * r + 2)]);
    if (!(std::fabs(det) > 1e-12 * bound))
        errors.fail(jsonPath, "the matrix is singular (its 3 × 3 part has determinant " +
                                  std::to_string(det) + "): it would flatten the object");
    return m;
}

ObjectTransform readTransform(const json& v, const std::string& jsonPath,
                              const SceneErrors& errors) {
    if (!v.is_object())
        errors.fail(jsonPath, "expected an object with \"translate\", \"rotate\", \"scale\" or "
                              "\"matrix\"");
    checkKeys(v, sTransformKeys, jsonPath, errors);
    ObjectTransform t;
    if (v.contains("matrix")) {
        if (v.contains("translate") || v.contains("rotate") || v.contains("scale"))
            errors.fail(jsonPath, "give either \"matrix\" or \"translate\"/\"rotate\"/\"scale\", "
                                  "not both");
        t.matrix = readMatrix(v.at("matrix"), join(jsonPath, "matrix"), errors);
        return t;
    }
    if (v.contains("translate"))
        t.translate = finiteTriple(v.at("translate"), join(jsonPath, "translate"),
                                   "x, y, z in scene units", errors);
    if (v.contains("rotate"))
        t.rotate = finiteTriple(v.at("rotate"), join(jsonPath, "rotate"),
                                "degrees about x, then y, then z", errors);
    if (v.contains("scale")) {
        const json& sc = v.at("scale");
        const std::string where = join(jsonPath, "scale");
        const auto positive = [](const json& x) {
            return isFiniteNumber(x) && x.get<double>() > 0.0;
        };
        if (sc.is_number()) {
            if (!positive(sc))
                errors.fail(where, "expected a positive finite number or 3 of them (to mirror, "
                                   "give a \"matrix\")");
            t.scale = glm::dvec3(sc.get<double>());
        } else if (sc.is_array() && sc.size() == 3 && std::all_of(sc.begin(), sc.end(), positive)) {
            t.scale = glm::dvec3(sc[0].get<double>(), sc[1].get<double>(), sc[2].get<double>());
        } else {
            errors.fail(where, "expected a positive finite number or 3 of them (to mirror, give "
                               "a \"matrix\")");
        }
    }
    return t;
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
        for (size_t k = 0; k < 5; ++k)
            tone[k] = a[k].get<float>();
        object.cmykg = tone;
    }
    if (v.contains("shader"))
        object.shader = readShader(v.at("shader"), join(jsonPath, "shader"), errors);
    if (v.contains("transform"))
        object.transform = readTransform(v.at("transform"), join(jsonPath, "transform"), errors);
    if (v.contains("shader_box")) {
        const std::string where = join(jsonPath, "shader_box");
        if (!object.shader)
            errors.fail(where, "a shader box needs a \"shader\" (it sets where the shader's "
                               "normalised coordinates run)");
        const json& b = v.at("shader_box");
        if (!b.is_array() || b.size() != 2)
            errors.fail(where, "expected [[x0, y0, z0], [x1, y1, z1]], the box's low and high "
                               "corner in scene units");
        const glm::dvec3 lo = finiteTriple(b[0], where + "[0]", "the low corner", errors);
        const glm::dvec3 hi = finiteTriple(b[1], where + "[1]", "the high corner", errors);
        if (!(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z))
            errors.fail(where, "the high corner must be above the low one on every axis");
        object.shaderBox = std::array<glm::dvec3, 2>{lo, hi};
    }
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

namespace {

/// cos and sin of an angle in degrees, exact (0, ±1) at multiples of 90° so that quarter turns
/// move vertices without rounding.
void cosSinDegrees(double degrees, double& c, double& s) {
    const double r = std::fmod(degrees, 360.0); // exact
    const double quarters = r / 90.0;           // exact when r is a multiple of 90
    if (quarters == std::floor(quarters)) {
        static const double kCos[4] = {1, 0, -1, 0}, kSin[4] = {0, 1, 0, -1};
        const int k = ((int(quarters) % 4) + 4) % 4;
        c = kCos[k];
        s = kSin[k];
        return;
    }
    constexpr double kPi = 3.14159265358979323846;
    c = std::cos(r * (kPi / 180.0));
    s = std::sin(r * (kPi / 180.0));
}

/// A float as the shortest decimal that reads back to it, as a double (0.92f → 0.92, not
/// 0.920000016689), so written scenes stay readable and read back to the same floats.
double shortestDouble(float x) {
    char buf[64];
    const auto res = std::to_chars(buf, buf + sizeof buf, x);
    return std::strtod(std::string(buf, res.ptr).c_str(), nullptr);
}

nlohmann::ordered_json triple(const glm::dvec3& v) {
    return nlohmann::ordered_json::array({v.x, v.y, v.z});
}

std::string meshPathFrom(const std::string& mesh, const std::string& folder) {
    std::error_code ec;
    fs::path abs = fs::weakly_canonical(fs::absolute(mesh), ec);
    if (ec) abs = fs::absolute(mesh).lexically_normal();
    fs::path base = fs::weakly_canonical(fs::absolute(folder.empty() ? "." : folder), ec);
    if (ec) base = fs::absolute(folder.empty() ? "." : folder).lexically_normal();
    // Relative within a common folder below the root; otherwise ("/tmp/a.json" naming
    // "/work/m.obj") the absolute path says more than "../../work/m.obj".
    size_t common = 0;
    for (auto a = abs.begin(), b = base.begin(); a != abs.end() && b != base.end() && *a == *b;
         ++a, ++b)
        ++common;
    const fs::path rel = abs.lexically_relative(base);
    return rel.empty() || common < 2 ? abs.string() : rel.generic_string();
}

} // namespace

glm::dmat4 transformMatrix(const ObjectTransform& t) {
    if (t.matrix) return *t.matrix;
    glm::dmat4 m(1.0);
    if (t.scale) {
        glm::dmat4 s(1.0);
        s[0][0] = t.scale->x;
        s[1][1] = t.scale->y;
        s[2][2] = t.scale->z;
        m = s * m;
    }
    if (t.rotate) {
        for (int axis = 0; axis < 3; ++axis) { // x, then y, then z
            double c, s;
            cosSinDegrees((*t.rotate)[axis], c, s);
            glm::dmat4 r(1.0);
            const int a = (axis + 1) % 3, b = (axis + 2) % 3; // the plane turned: a → b
            r[a][a] = c;
            r[a][b] = s;
            r[b][a] = -s;
            r[b][b] = c;
            m = r * m;
        }
    }
    if (t.translate) {
        glm::dmat4 tr(1.0);
        tr[3] = glm::dvec4(*t.translate, 1.0);
        m = tr * m;
    }
    return m;
}

std::string sceneJson(const Scene& scene, const std::string& folder) {
    using ojson = nlohmann::ordered_json;
    std::string out = "{\n";
    if (scene.voxel) out += "  \"voxel\": " + triple(*scene.voxel).dump() + ",\n";
    if (scene.scale) out += "  \"scale\": " + ojson(*scene.scale).dump() + ",\n";
    if (scene.size) out += "  \"size\": " + ojson(*scene.size).dump() + ",\n";
    out += "  \"objects\": [\n";
    for (size_t k = 0; k < scene.objects.size(); ++k) {
        const SceneObject& o = scene.objects[k];
        ojson j;
        j["mesh"] = meshPathFrom(o.mesh, folder);
        if (!o.name.empty()) j["name"] = o.name;
        if (o.priority) j["priority"] = *o.priority;
        if (o.rgba) {
            j["rgba"] = ojson::array();
            for (int c = 0; c < 4; ++c)
                j["rgba"].push_back(shortestDouble((*o.rgba)[c]));
        }
        if (o.alpha) j["alpha"] = shortestDouble(*o.alpha);
        if (o.cmykg) {
            j["cmykg"] = ojson::array();
            for (float x : *o.cmykg)
                j["cmykg"].push_back(shortestDouble(x));
        }
        if (o.shader) {
            ojson sh;
            sh["type"] = o.shader->type;
            for (auto it = o.shader->params.begin(); it != o.shader->params.end(); ++it)
                sh[it.key()] = it.value();
            j["shader"] = sh;
        }
        if (o.shaderBox)
            j["shader_box"] = ojson::array({triple((*o.shaderBox)[0]), triple((*o.shaderBox)[1])});
        if (o.transform) {
            const ObjectTransform& t = *o.transform;
            ojson tj = ojson::object();
            if (t.matrix) {
                tj["matrix"] = ojson::array();
                for (int r = 0; r < 4; ++r)
                    tj["matrix"].push_back(ojson::array({(*t.matrix)[0][r], (*t.matrix)[1][r],
                                                         (*t.matrix)[2][r], (*t.matrix)[3][r]}));
            } else {
                if (t.translate) tj["translate"] = triple(*t.translate);
                if (t.rotate) tj["rotate"] = triple(*t.rotate);
                if (t.scale) {
                    const glm::dvec3 sc = *t.scale;
                    tj["scale"] = sc.x == sc.y && sc.y == sc.z ? ojson(sc.x) : triple(sc);
                }
            }
            j["transform"] = tj;
        }
        out += "    " + j.dump() + (k + 1 < scene.objects.size() ? ",\n" : "\n");
    }
    out += "  ]\n}\n";
    return out;
}

void writeScene(const std::string& path, const Scene& scene) {
    const std::string text = sceneJson(scene, fs::path(path).parent_path().string());
    writeFileAtomically(path, text, "write scene: " + path);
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
