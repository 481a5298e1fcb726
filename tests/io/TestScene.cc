// Tests of scene files (io/Scene.h): every field, path resolution against the scene's folder, and
// each class of error with the file, the JSON path and the hint in its message.
#include <metamer/core/Error.h>
#include <metamer/io/Scene.h>

#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

using namespace metamer;
namespace fs = std::filesystem;

namespace {

#define EXPECT_CONTAINS(text, part)                                                                \
    EXPECT_NE(std::string(text).find(part), std::string::npos) << "in: " << (text)

// A unit cube as text OBJ: 8 vertices, 12 triangles.
const char* kCubeObj = R"(# unit cube
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
f 1 3 2
f 1 4 3
f 5 6 7
f 5 7 8
f 1 2 6
f 1 6 5
f 2 3 7
f 2 7 6
f 3 4 8
f 3 8 7
f 4 1 5
f 4 5 8
)";

class SceneTest : public ::testing::Test {
protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        mDir = fs::temp_directory_path() /
               ("metamer-scene-" + std::to_string(getpid()) + "-" + info->name());
        fs::remove_all(mDir);
        fs::create_directories(mDir);
        write("cube.obj", kCubeObj);
    }
    void TearDown() override { fs::remove_all(mDir); }

    /// Writes text to dir/relative and returns its path.
    std::string write(const std::string& relative, const std::string& text) const {
        const fs::path path = mDir / relative;
        fs::create_directories(path.parent_path());
        std::ofstream(path, std::ios::binary) << text;
        return path.string();
    }

    /// The message of the InputError readScene throws for this scene text ("" and a failure if
    /// it throws none).
    std::string readError(const std::string& text) const {
        const std::string path = write("scene.json", text);
        try {
            readScene(path);
        } catch (const InputError& e) {
            return e.what();
        }
        ADD_FAILURE() << "expected an InputError for: " << text;
        return "";
    }

    fs::path mDir;
};

} // namespace

TEST_F(SceneTest, ReadsEveryField) {
    const std::string path = write("scene.json", R"({
        "voxel": [0.0423, 0.0847, 0.027], "scale": 25.4, "size": 80,
        "objects": [
            {"mesh": "cube.obj", "name": "skin", "priority": -2, "rgba": [0.1, 0.2, 0.3, 0.4],
             "alpha": 0.75, "shader": {"type": "plane-cut", "axis": "x", "alpha": 0}},
            {"mesh": "cube.obj"}
        ]})");
    const Scene scene = readScene(path);
    EXPECT_EQ(scene.path, path);
    ASSERT_TRUE(scene.voxel);
    EXPECT_DOUBLE_EQ(scene.voxel->x, 0.0423);
    EXPECT_DOUBLE_EQ(scene.voxel->y, 0.0847);
    EXPECT_DOUBLE_EQ(scene.voxel->z, 0.027);
    ASSERT_TRUE(scene.scale);
    EXPECT_DOUBLE_EQ(*scene.scale, 25.4);
    ASSERT_TRUE(scene.size);
    EXPECT_DOUBLE_EQ(*scene.size, 80.0);
    ASSERT_EQ(scene.objects.size(), 2u);

    const SceneObject& skin = scene.objects[0];
    EXPECT_TRUE(fs::equivalent(skin.mesh, mDir / "cube.obj"));
    EXPECT_EQ(skin.name, "skin");
    ASSERT_TRUE(skin.priority);
    EXPECT_EQ(*skin.priority, -2);
    ASSERT_TRUE(skin.rgba);
    EXPECT_EQ(*skin.rgba, glm::vec4(0.1f, 0.2f, 0.3f, 0.4f));
    ASSERT_TRUE(skin.alpha);
    EXPECT_EQ(*skin.alpha, 0.75f);
    ASSERT_TRUE(skin.shader);
    EXPECT_EQ(skin.shader->type, "plane-cut");
    EXPECT_EQ(skin.shader->params, nlohmann::json::parse(R"({"axis": "x", "alpha": 0})"));
    EXPECT_EQ(skin.shader->where, path + ": objects[0].shader");

    const SceneObject& plain = scene.objects[1];
    EXPECT_TRUE(fs::equivalent(plain.mesh, mDir / "cube.obj"));
    EXPECT_EQ(plain.name, "");
    EXPECT_FALSE(plain.priority);
    EXPECT_FALSE(plain.rgba);
    EXPECT_FALSE(plain.alpha);
    EXPECT_FALSE(plain.shader);
}

TEST_F(SceneTest, OptionalTopLevelKeysMayBeLeftOut) {
    const Scene scene = readScene(write("scene.json", R"({"objects": [{"mesh": "cube.obj"}]})"));
    EXPECT_FALSE(scene.voxel);
    EXPECT_FALSE(scene.scale);
    EXPECT_FALSE(scene.size);
    EXPECT_EQ(scene.objects.size(), 1u);
}

TEST_F(SceneTest, IntegralNumbersAreIntegerPriorities) {
    const Scene scene =
        readScene(write("scene.json", R"({"objects": [{"mesh": "cube.obj", "priority": 3.0}]})"));
    EXPECT_EQ(scene.objects[0].priority, 3);
}

TEST_F(SceneTest, MeshPathsAreRelativeToTheSceneFolder) {
    write("meshes/part.obj", kCubeObj);
    const std::string absolute = (mDir / "cube.obj").string();
    const std::string path =
        write("scenes/deep/scene.json", R"({"objects": [{"mesh": "../../meshes/part.obj"},
            {"mesh": ")" + absolute + R"("}]})");
    const Scene scene = readScene(path);
    EXPECT_TRUE(fs::equivalent(scene.objects[0].mesh, mDir / "meshes" / "part.obj"));
    EXPECT_EQ(scene.objects[1].mesh, absolute);
}

TEST_F(SceneTest, SceneNamedWithoutAFolderResolvesAgainstTheWorkingDirectory) {
    write("scene.json", R"({"objects": [{"mesh": "cube.obj"}]})");
    const fs::path previous = fs::current_path();
    fs::current_path(mDir);
    Scene scene;
    EXPECT_NO_THROW(scene = readScene("scene.json"));
    fs::current_path(previous);
    ASSERT_EQ(scene.objects.size(), 1u);
    EXPECT_TRUE(fs::equivalent(mDir / scene.objects[0].mesh, mDir / "cube.obj"));
}

TEST_F(SceneTest, MissingMeshNamesSceneJsonPathAndMesh) {
    const std::string m =
        readError(R"({"objects": [{"mesh": "cube.obj"}, {"mesh": "sub/missing.obj"}]})");
    EXPECT_CONTAINS(m, "read scene: " + (mDir / "scene.json").string() + ": objects[1].mesh: ");
    EXPECT_CONTAINS(m, "'sub/missing.obj' not found");
    EXPECT_CONTAINS(m, (mDir / "sub" / "missing.obj").string());
    fs::create_directories(mDir / "folder.obj");
    EXPECT_CONTAINS(readError(R"({"objects": [{"mesh": "folder.obj"}]})"), "is a folder");
}

TEST_F(SceneTest, UnknownKeysAtEveryLevelSuggestTheIntendedOne) {
    EXPECT_CONTAINS(readError(R"({"objects": [{"mesh": "cube.obj"},
                                              {"mesh": "cube.obj", "prority": 1}]})"),
                    "scene.json: objects[1]: unknown key 'prority' (did you mean 'priority'?)");
    EXPECT_CONTAINS(readError(R"({"voxl": [1, 1, 1], "objects": [{"mesh": "cube.obj"}]})"),
                    "scene.json: unknown key 'voxl' (did you mean 'voxel'?)");
    EXPECT_CONTAINS(readError(R"({"objects": [{"mesh": "cube.obj",
                                  "shader": {"type": "plane-cut", "postion": 0.5, "alpha": 0}}]})"),
                    "scene.json: objects[0].shader: unknown key 'postion' (did you mean "
                    "'position'?)");
    // Nothing close: no hint, but still an error.
    const std::string m = readError(R"({"objects": [{"mesh": "cube.obj", "zzzzzzzz": 1}]})");
    EXPECT_CONTAINS(m, "objects[0]: unknown key 'zzzzzzzz'");
    EXPECT_EQ(m.find("did you mean"), std::string::npos) << m;
}

TEST_F(SceneTest, WrongTypesNameThePathAndTheExpectedType) {
    // A scene whose objects array is [a, b, ...], and one whose top level has extra keys.
    const auto objects = [](const std::string& list) { return R"({"objects": [)" + list + "]}"; };
    const auto top = [](const std::string& keys) {
        return "{" + keys + R"(, "objects": [{"mesh": "cube.obj"}]})";
    };
    struct Case {
        std::string scene;
        std::string expected;
    };
    const std::vector<Case> cases = {
        {objects(R"({"mesh": "cube.obj", "rgba": [1, 1, 1]})"),
         "scene.json: objects[0].rgba: expected an array of 4 numbers in [0, 1]"},
        {objects(R"({"mesh": "cube.obj"}, {"mesh": "cube.obj", "rgba": [1, 1, 1.5, 1]})"),
         "scene.json: objects[1].rgba: expected an array of 4 numbers in [0, 1]"},
        {objects(R"({"mesh": "cube.obj", "rgba": "red"})"),
         "scene.json: objects[0].rgba: expected an array of 4 numbers in [0, 1]"},
        {objects(R"({"mesh": "cube.obj", "alpha": "clear"})"),
         "scene.json: objects[0].alpha: expected a number in [0, 1]"},
        {objects(R"({"mesh": "cube.obj", "alpha": -0.1})"),
         "scene.json: objects[0].alpha: expected a number in [0, 1]"},
        {objects(R"({"mesh": "cube.obj", "priority": 1.5})"),
         "scene.json: objects[0].priority: expected an integer"},
        {objects(R"({"mesh": "cube.obj", "priority": "2"})"),
         "scene.json: objects[0].priority: expected an integer"},
        {objects(R"({"mesh": "cube.obj", "priority": 1e12})"),
         "scene.json: objects[0].priority: expected an integer"},
        {objects(R"({"mesh": "cube.obj", "name": 3})"),
         "scene.json: objects[0].name: expected a string"},
        {objects(R"({"mesh": 3})"), "scene.json: objects[0].mesh: expected a non-empty string"},
        {objects(R"({"mesh": ""})"), "scene.json: objects[0].mesh: expected a non-empty string"},
        {objects(R"({"name": "skin"})"), "scene.json: objects[0]: missing \"mesh\""},
        {objects(R"("cube.obj")"), "scene.json: objects[0]: expected an object"},
        {objects(""), "scene.json: objects: expected a non-empty array of objects"},
        {R"({"objects": {"mesh": "cube.obj"}})",
         "scene.json: objects: expected a non-empty array of objects"},
        {R"({"voxel": [1, 1, 1]})", "scene.json: missing \"objects\""},
        {top(R"("voxel": [0.1, 0.1])"),
         "scene.json: voxel: expected an array of 3 positive finite numbers (mm)"},
        {top(R"("voxel": [0.1, 0, 0.1])"), "scene.json: voxel: expected an array of 3 positive"},
        {top(R"("voxel": [0.1, "a", 0.1])"), "scene.json: voxel: expected an array of 3 positive"},
        {top(R"("voxel": [0.1, 1e999, 0.1])"),
         "scene.json: invalid JSON: number overflow parsing '1e999'"},
        {top(R"("voxel": 0.1)"), "scene.json: voxel: expected an array of 3 positive"},
        {top(R"("scale": -1)"), "scene.json: scale: expected a positive finite number"},
        {top(R"("scale": 0)"), "scene.json: scale: expected a positive finite number"},
        {top(R"("size": "80")"), "scene.json: size: expected a positive finite number"},
        {"[1, 2]", "scene.json: expected a JSON object at the top level"},
    };
    for (const auto& c : cases)
        EXPECT_CONTAINS(readError(c.scene), c.expected);
}

TEST_F(SceneTest, ShaderTypeIsCheckedAndItsParametersAtReadTime) {
    EXPECT_CONTAINS(readError(R"({"objects": [{"mesh": "cube.obj", "shader": {"alpha": 0}}]})"),
                    "scene.json: objects[0].shader: missing \"type\"");
    EXPECT_CONTAINS(readError(R"({"objects": [{"mesh": "cube.obj", "shader": {"type": 1}}]})"),
                    "scene.json: objects[0].shader.type: expected a string");
    EXPECT_CONTAINS(readError(R"({"objects": [{"mesh": "cube.obj", "shader": "noise"}]})"),
                    "scene.json: objects[0].shader: expected an object");
    const std::string unknown = readError(
        R"({"objects": [{"mesh": "cube.obj", "shader": {"type": "plane-cutt", "alpha": 0}}]})");
    EXPECT_CONTAINS(unknown, "scene.json: objects[0].shader.type: unknown shader 'plane-cutt' "
                             "(did you mean 'plane-cut'?)");
    EXPECT_CONTAINS(unknown, "known: ");
    EXPECT_CONTAINS(unknown, "gradient");
    // A parameter error surfaces when the scene is read, with the parameter's path.
    EXPECT_CONTAINS(readError(R"({"objects": [{"mesh": "cube.obj"}, {"mesh": "cube.obj",
                        "shader": {"type": "gradient", "alpha_to": 4}}]})"),
                    "scene.json: objects[1].shader.alpha_to: expected a number in [0, 1]");
    EXPECT_CONTAINS(readError(R"({"objects": [{"mesh": "cube.obj",
                        "shader": {"type": "plane-cut", "axis": "x", "normal": [1, 0, 0],
                                   "offset": 0, "alpha": 0}}]})"),
                    "read scene: " + (mDir / "scene.json").string() +
                        ": objects[0].shader: give either");
}

TEST_F(SceneTest, InvalidJsonGivesLineAndColumn) {
    const std::string line3 = R"(    {"mesh": "cube.obj",})";
    const std::string text = "{\n  \"objects\": [\n" + line3 + "\n  ]\n}\n";
    const std::string m = readError(text);
    const size_t column = line3.find('}') + 1;
    EXPECT_CONTAINS(m, "scene.json: line 3, column " + std::to_string(column) + ": invalid JSON");
    EXPECT_EQ(m.find("[json.exception"), std::string::npos) << m;
    // Truncated input: the error is at the end.
    EXPECT_CONTAINS(readError("{\"objects\": [\n"), "line 2, column 1: invalid JSON");
}

TEST_F(SceneTest, DuplicateKeysAreErrors) {
    EXPECT_CONTAINS(readError(R"({"objects": [{"mesh": "cube.obj"},
                        {"mesh": "cube.obj", "name": "a", "name": "b"}]})"),
                    "scene.json: objects[1]: key 'name' appears twice");
    EXPECT_CONTAINS(readError(R"({"size": 1, "objects": [{"mesh": "cube.obj"}], "size": 2})"),
                    "scene.json: key 'size' appears twice");
    EXPECT_CONTAINS(readError(R"({"objects": [{"mesh": "cube.obj", "shader":
                        {"type": "plane-cut", "alpha": 0, "alpha": 1}}]})"),
                    "scene.json: objects[0].shader: key 'alpha' appears twice");
}

TEST_F(SceneTest, EmptyAndMissingFilesAreErrors) {
    EXPECT_CONTAINS(readError(""), "scene.json: the file is empty");
    EXPECT_CONTAINS(readError(" \n\t\n"), "scene.json: the file is empty");
    const std::string missing = (mDir / "nothing.json").string();
    try {
        readScene(missing);
        ADD_FAILURE() << "expected an InputError";
    } catch (const InputError& e) {
        EXPECT_CONTAINS(e.what(), "read scene: " + missing + ": cannot open");
    }
}

TEST(SceneFromMeshFiles, OneObjectPerMeshNamedByItsStem) {
    const Scene scene = sceneFromMeshFiles({"a/bunny.ply", "dragon.OBJ", "/x/y/z.tar.stl"});
    EXPECT_TRUE(scene.path.empty());
    ASSERT_EQ(scene.objects.size(), 3u);
    EXPECT_EQ(scene.objects[0].mesh, "a/bunny.ply");
    EXPECT_EQ(scene.objects[0].name, "bunny");
    EXPECT_EQ(scene.objects[1].name, "dragon");
    EXPECT_EQ(scene.objects[2].name, "z.tar");
    for (const auto& o : scene.objects) {
        EXPECT_FALSE(o.priority);
        EXPECT_FALSE(o.rgba);
        EXPECT_FALSE(o.alpha);
        EXPECT_FALSE(o.shader);
    }
}

TEST(IsSceneFile, ByExtensionCaseInsensitively) {
    EXPECT_TRUE(isSceneFile("scene.json"));
    EXPECT_TRUE(isSceneFile("dir/Scene.JSON"));
    EXPECT_TRUE(isSceneFile("a.b.Json"));
    EXPECT_FALSE(isSceneFile("bunny.obj"));
    EXPECT_FALSE(isSceneFile("scene.json.bak"));
    EXPECT_FALSE(isSceneFile("dir.json/mesh.obj"));
    EXPECT_FALSE(isSceneFile("json"));
    EXPECT_FALSE(isSceneFile(".json")); // a hidden file named ".json" has no extension
}

namespace {

TEST_F(SceneTest, RawTonesCmykg) {
    const Scene s = readScene(write("scene.json", R"({"objects": [
        {"mesh": "cube.obj", "cmykg": [0.1, 0.2, 0.3, 0.4, 1]}, {"mesh": "cube.obj"}]})"));
    ASSERT_EQ(s.objects.size(), 2u);
    ASSERT_TRUE(s.objects[0].cmykg);
    const std::array<float, 5> expected = {0.1f, 0.2f, 0.3f, 0.4f, 1.0f};
    EXPECT_EQ(*s.objects[0].cmykg, expected);
    EXPECT_FALSE(s.objects[1].cmykg);
    for (const char* bad : {R"([0.1, 0.2, 0.3, 0.4])", R"([0, 0, 0, 0, 1.5])",
                            R"([0, 0, 0, -0.1, 1])", R"("cyan")", R"([0, 0, 0, 0, "a"])"})
        EXPECT_CONTAINS(
            readError(std::string(R"({"objects": [{"mesh": "cube.obj", "cmykg": )") + bad + "}]}"),
            "scene.json: objects[0].cmykg: expected an array of 5 numbers in [0, 1]");
    EXPECT_CONTAINS(readError(R"({"objects": [{"mesh": "cube.obj", "cmykq": [0, 0, 0, 0, 0]}]})"),
                    "did you mean 'cmykg'");
}

} // namespace

namespace {

TEST_F(SceneTest, TransformsInEachForm) {
    const Scene s = readScene(write("scene.json", R"({"objects": [
        {"mesh": "cube.obj", "transform": {"translate": [1, 2, 3], "rotate": [0, 0, 90],
                                           "scale": 2}},
        {"mesh": "cube.obj", "transform": {"scale": [1, 2, 3]}},
        {"mesh": "cube.obj", "transform": {"matrix": [[0, -1, 0, 4], [1, 0, 0, 5],
                                                      [0, 0, 2, 6], [0, 0, 0, 1]]}},
        {"mesh": "cube.obj", "transform": {"matrix": [1, 0, 0, 0, 0, 1, 0, 0,
                                                      0, 0, 1, 0, 0, 0, 0, 1]}},
        {"mesh": "cube.obj"}]})"));
    ASSERT_EQ(s.objects.size(), 5u);
    const ObjectTransform& a = *s.objects[0].transform;
    EXPECT_EQ(*a.translate, glm::dvec3(1, 2, 3));
    EXPECT_EQ(*a.rotate, glm::dvec3(0, 0, 90));
    EXPECT_EQ(*a.scale, glm::dvec3(2, 2, 2));
    EXPECT_FALSE(a.matrix);
    EXPECT_EQ(*s.objects[1].transform->scale, glm::dvec3(1, 2, 3));
    EXPECT_FALSE(s.objects[1].transform->translate);
    // T · Rz(90) · S(2) sends x to 2y, y to −2x, z to 2z, then adds (1, 2, 3); the matrix of the
    // third object is the same rotation with scale (1, 1, 2), and rows are rows.
    const glm::dmat4 m = transformMatrix(a);
    EXPECT_EQ(glm::dvec3(m * glm::dvec4(1, 0, 0, 1)), glm::dvec3(1, 4, 3));
    EXPECT_EQ(glm::dvec3(m * glm::dvec4(0, 1, 0, 1)), glm::dvec3(-1, 2, 3));
    EXPECT_EQ(glm::dvec3(m * glm::dvec4(0, 0, 1, 1)), glm::dvec3(1, 2, 5));
    const glm::dmat4 n = transformMatrix(*s.objects[2].transform);
    EXPECT_EQ(glm::dvec3(n * glm::dvec4(1, 0, 0, 1)), glm::dvec3(4, 6, 6));
    EXPECT_EQ(glm::dvec3(n * glm::dvec4(0, 0, 1, 1)), glm::dvec3(4, 5, 8));
    EXPECT_EQ(transformMatrix(*s.objects[3].transform), glm::dmat4(1.0));
    EXPECT_FALSE(s.objects[4].transform);
    // Rotations by any multiple of 90° are exact, negative ones and beyond 360° included.
    ObjectTransform quarter;
    quarter.rotate = glm::dvec3(-270, 450, 180);
    const glm::dmat4 q = transformMatrix(quarter);
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r)
            EXPECT_TRUE(q[c][r] == 0 || q[c][r] == 1 || q[c][r] == -1) << c << " " << r;
}

TEST_F(SceneTest, BadTransformsNameThePathAndTheProblem) {
    const auto error = [&](const std::string& transform) {
        return readError(
            R"({"objects": [{"mesh": "cube.obj"}, {"mesh": "cube.obj", "transform": )" + transform +
            "}]}");
    };
    EXPECT_CONTAINS(error(R"([1, 2, 3])"), "scene.json: objects[1].transform: expected an object");
    EXPECT_CONTAINS(error(R"({"translat": [1, 2, 3]})"),
                    "objects[1].transform: unknown key 'translat' (did you mean 'translate'?)");
    EXPECT_CONTAINS(error(R"({"translate": [1, 2]})"),
                    "objects[1].transform.translate: expected an array of 3 finite numbers");
    EXPECT_CONTAINS(error(R"({"translate": [1, "2", 3]})"),
                    "objects[1].transform.translate: expected an array of 3 finite numbers");
    EXPECT_CONTAINS(error(R"({"rotate": 90})"),
                    "objects[1].transform.rotate: expected an array of 3 finite numbers (degrees");
    EXPECT_CONTAINS(error(R"({"rotate": [0, 0, 1e999]})"), "invalid JSON");
    for (const char* scale : {"0", "-1", "[1, 0, 1]", "[1, -2, 1]", "[1, 1]", "\"2\""})
        EXPECT_CONTAINS(error(std::string(R"({"scale": )") + scale + "}"),
                        "objects[1].transform.scale: expected a positive finite number or 3 of "
                        "them (to mirror, give a \"matrix\")");
    EXPECT_CONTAINS(error(R"({"matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1],
                              "translate": [1, 2, 3]})"),
                    "objects[1].transform: give either \"matrix\" or");
    EXPECT_CONTAINS(error(R"({"matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0]})"),
                    "objects[1].transform.matrix: expected a 4 × 4 matrix");
    EXPECT_CONTAINS(error(R"({"matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1], [0, 0, 0, 1]]})"),
                    "objects[1].transform.matrix: expected a 4 × 4 matrix");
    EXPECT_CONTAINS(error(R"({"matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0.5, 1]})"),
                    "objects[1].transform.matrix: the last row must be [0, 0, 0, 1]");
    EXPECT_CONTAINS(error(R"({"matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 2]})"),
                    "the last row must be [0, 0, 0, 1]");
    EXPECT_CONTAINS(error(R"({"matrix": [1, 2, 3, 0, 2, 4, 6, 0, 0, 0, 1, 0, 0, 0, 0, 1]})"),
                    "objects[1].transform.matrix: the matrix is singular");
    EXPECT_CONTAINS(error(R"({"matrix": [1e-9, 0, 0, 0, 0, 1e-9, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1]})"),
                    "the matrix is singular");
    // A tiny but regular matrix is not singular: the test is relative.
    EXPECT_NO_THROW(readScene(write("tiny.json", R"({"objects": [{"mesh": "cube.obj", "transform":
        {"matrix": [1e-9, 0, 0, 0, 0, 1e-9, 0, 0, 0, 0, 1e-9, 0, 0, 0, 0, 1]}}]})")));
}

TEST_F(SceneTest, WrittenScenesReadBackEqual) {
    write("parts/cube.obj", kCubeObj);
    const std::string path = write("scene.json", R"({"voxel": [0.1, 0.2, 0.3], "scale": 2,
        "objects": [
        {"mesh": "parts/cube.obj", "name": "a", "priority": -3, "rgba": [0.92, 0.76, 0.66, 0.1],
         "alpha": 0.2, "cmykg": [0.1, 0.2, 0.3, 0.4, 0.5],
         "shader": {"type": "plane-cut", "axis": "z", "position": 0.25, "alpha": 0},
         "transform": {"translate": [1.5, -2, 1e-3], "rotate": [10, 20, 30.5], "scale": [1, 2, 3]},
         "shader_box": [[0, 0, 0], [1, 2, 3.5]]},
        {"mesh": "cube.obj", "transform": {"matrix": [[0, -1, 0, 4], [1, 0, 0, 5],
                                                      [0, 0, 2, 6], [0, 0, 0, 1]]}},
        {"mesh": "cube.obj", "transform": {"scale": 0.1}}]})");
    const Scene s = readScene(path);
    const fs::path other = mDir / "elsewhere" / "deeper";
    fs::create_directories(other);
    const std::string text = sceneJson(s, other.string());
    EXPECT_CONTAINS(text, "\"mesh\":\"../../parts/cube.obj\"");
    EXPECT_CONTAINS(text, "\"rgba\":[0.92,0.76,0.66,0.1]");
    EXPECT_CONTAINS(text, "\"scale\":0.1}");
    // Paths that share no folder below the root stay absolute.
    EXPECT_CONTAINS(sceneJson(s, "/"),
                    "\"mesh\":\"" + fs::weakly_canonical(mDir / "parts/cube.obj").string() + "\"");
    writeScene((other / "copy.json").string(), s);
    EXPECT_EQ(text, [&] {
        std::ifstream in(other / "copy.json", std::ios::binary);
        return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }());
    const Scene r = readScene((other / "copy.json").string());
    EXPECT_EQ(r.voxel, s.voxel);
    EXPECT_EQ(r.scale, s.scale);
    EXPECT_EQ(r.size, s.size);
    ASSERT_EQ(r.objects.size(), s.objects.size());
    for (size_t k = 0; k < s.objects.size(); ++k) {
        const SceneObject &a = s.objects[k], &b = r.objects[k];
        EXPECT_TRUE(fs::equivalent(a.mesh, b.mesh)) << k;
        EXPECT_EQ(a.name, b.name);
        EXPECT_EQ(a.priority, b.priority);
        EXPECT_EQ(a.rgba, b.rgba);
        EXPECT_EQ(a.alpha, b.alpha);
        EXPECT_EQ(a.cmykg, b.cmykg);
        EXPECT_EQ(bool(a.shader), bool(b.shader));
        if (a.shader) {
            EXPECT_EQ(a.shader->type, b.shader->type);
            EXPECT_EQ(a.shader->params, b.shader->params);
        }
        EXPECT_EQ(a.shaderBox, b.shaderBox);
        ASSERT_TRUE(a.transform && b.transform);
        EXPECT_EQ(a.transform->translate, b.transform->translate);
        EXPECT_EQ(a.transform->rotate, b.transform->rotate);
        EXPECT_EQ(a.transform->scale, b.transform->scale);
        EXPECT_EQ(a.transform->matrix, b.transform->matrix);
    }
    ASSERT_TRUE(s.objects[0].shaderBox);
    EXPECT_EQ((*s.objects[0].shaderBox)[1], glm::dvec3(1, 2, 3.5));
    // Written again from what was read: the same bytes.
    EXPECT_EQ(sceneJson(r, other.string()), text);
}

} // namespace

namespace {

TEST_F(SceneTest, ShaderBoxNeedsAShaderAndTwoOrderedCorners) {
    const auto error = [&](const std::string& keys) {
        return readError(R"({"objects": [{"mesh": "cube.obj", )" + keys + "}]}");
    };
    const std::string shader = R"("shader": {"type": "plane-cut", "alpha": 0}, )";
    EXPECT_CONTAINS(error(R"("shader_box": [[0, 0, 0], [1, 1, 1]])"),
                    "objects[0].shader_box: a shader box needs a \"shader\"");
    EXPECT_CONTAINS(error(shader + R"("shader_box": [[0, 0, 0]])"),
                    "objects[0].shader_box: expected [[x0, y0, z0], [x1, y1, z1]]");
    EXPECT_CONTAINS(error(shader + R"("shader_box": [[0, 0, 0], [1, 1]])"),
                    "objects[0].shader_box[1]: expected an array of 3 finite numbers");
    EXPECT_CONTAINS(error(shader + R"("shader_box": [[0, 0, 0], [1, 0, 1]])"),
                    "objects[0].shader_box: the high corner must be above the low one");
    EXPECT_CONTAINS(error(R"("shader_bx": 1)"), "did you mean 'shader_box'");
}

} // namespace
