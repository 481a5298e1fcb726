// End-to-end tests of the metamer command, run as a real binary (METAMER_BINARY) in a fresh
// folder: exit status, what stdout and stderr say, what files it leaves. Every failing run must
// leave the folder as it found it (no output, no ".NAME.partial-PID" temporary).
#include "CliTestUtil.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include <regex>

using namespace metamer::test;

namespace {

#define EXPECT_CONTAINS(text, part)                                                                \
    EXPECT_TRUE(contains(text, part)) << "expected '" << (part) << "' in:\n" << (text)
#define EXPECT_NOT_CONTAINS(text, part)                                                            \
    EXPECT_FALSE(contains(text, part)) << "did not expect '" << (part) << "' in:\n" << (text)

/// The 2 mm cube [0,2]^3 used by most tests. At 0.1 mm voxels its 20^3 voxel centres are all
/// inside (none lies on a face), so the counts are known exactly: owned = 20^3, surface = the
/// voxels with a face neighbour outside = 20^3 - 18^3.
constexpr double kCubeSide = 2.0;
constexpr const char* kVoxel = "0.1,0.1,0.1";
constexpr uint64_t kCubeOwned = 20 * 20 * 20;
constexpr uint64_t kCubeSurface = 20 * 20 * 20 - 18 * 18 * 18;

std::string cubeObj() {
    return objText(boxMesh({0, 0, 0}, {kCubeSide, kCubeSide, kCubeSide}));
}

/// One line of "objects:" in the output of voxelize and info.
struct ObjectLine {
    int id = 0;
    std::string name;
    int priority = 0;
    uint64_t owned = 0, surface = 0;
};

std::vector<ObjectLine> parseObjects(const std::string& text) {
    static const std::regex line(
        R"(^\s*(\d+)\s+(\S+)\s+priority\s+(-?\d+)\s+(\d+) voxels\s+(\d+) surface)");
    std::vector<ObjectLine> out;
    std::istringstream in(text);
    std::string l;
    while (std::getline(in, l)) {
        std::smatch m;
        if (!std::regex_search(l, m, line)) continue;
        ObjectLine o;
        o.id = std::stoi(m[1]);
        o.name = m[2];
        o.priority = std::stoi(m[3]);
        o.owned = std::stoull(m[4]);
        o.surface = std::stoull(m[5]);
        out.push_back(o);
    }
    return out;
}

const ObjectLine* findObject(const std::vector<ObjectLine>& objects, const std::string& name) {
    for (const auto& o : objects)
        if (o.name == name) return &o;
    return nullptr;
}

/// Reads one grid of an OpenVDB file with OpenVDB itself (not Metamer's reader), as an oracle.
template <typename GridT>
typename GridT::Ptr readGrid(const fs::path& path, const std::string& name) {
    openvdb::initialize();
    openvdb::io::File file(path.string());
    file.open(/*delayLoad=*/false);
    const openvdb::GridBase::Ptr base = file.readGrid(name);
    file.close();
    return openvdb::gridPtrCast<GridT>(base);
}

class CliTest : public ::testing::Test {
protected:
    /// Runs a command that must fail with `code`, and checks that it printed nothing on stdout,
    /// said each of `parts` on stderr, and left no file behind.
    CliResult expectFailure(const std::vector<std::string>& args, int code,
                            const std::vector<std::string>& parts) {
        const auto before = sandbox.files();
        const CliResult r = sandbox.run(args);
        EXPECT_TRUE(r.exited && r.exitCode == code)
            << "expected exit " << code << ", got " << r.describe();
        EXPECT_EQ(r.out, "") << "errors go to stderr";
        EXPECT_TRUE(contains(r.err, "metamer")) << r.err;
        for (const auto& p : parts)
            EXPECT_CONTAINS(r.err, p);
        expectNothingNew(before);
        return r;
    }

    void expectNothingNew(const std::set<std::string>& before) const {
        const auto extra = newFiles(before, sandbox.files());
        EXPECT_TRUE(extra.empty()) << "left behind: " << joinNames(extra);
    }

    CliResult expectSuccess(const std::vector<std::string>& args) {
        const CliResult r = sandbox.run(args);
        EXPECT_TRUE(r.exited && r.exitCode == 0) << r.describe();
        return r;
    }

    CliSandbox sandbox;
};

// ---- Usage errors: exit 2 ----

TEST_F(CliTest, NoArgumentsIsUsageError) {
    const CliResult r = sandbox.run({});
    EXPECT_TRUE(r.exited && r.exitCode == 2) << r.describe();
    const std::string all = r.out + r.err;
    EXPECT_CONTAINS(all, "Usage");
    EXPECT_CONTAINS(all, "voxelize");
    EXPECT_CONTAINS(all, "info");
    EXPECT_TRUE(sandbox.files().empty());
}

TEST_F(CliTest, UnknownToolSuggestsTheNearestOne) {
    sandbox.write("cube.obj", cubeObj());
    expectFailure({"voxelise", "cube.obj", "-o", "out.vdb"}, 2,
                  {"voxelise", "did you mean", "'voxelize'"});
}

TEST_F(CliTest, HelpOfUnknownToolSuggestsTheNearestOne) {
    expectFailure({"help", "voxelise"}, 2, {"voxelise", "did you mean", "'voxelize'"});
}

TEST_F(CliTest, UnknownOptionSuggestsTheNearestOne) {
    sandbox.write("cube.obj", cubeObj());
    expectFailure({"voxelize", "--voxle", kVoxel, "cube.obj", "-o", "out.vdb"}, 2,
                  {"--voxle", "did you mean", "'--voxel'", "metamer help voxelize"});
}

TEST_F(CliTest, UsageMessagesHaveOnePrefix) {
    sandbox.write("cube.obj", cubeObj());
    const CliResult r =
        expectFailure({"voxelize", "--voxle", kVoxel, "cube.obj", "-o", "out.vdb"}, 2, {"--voxle"});
    EXPECT_NOT_CONTAINS(r.err, "metamer: metamer");
}

TEST_F(CliTest, MissingOutputValue) {
    sandbox.write("cube.obj", cubeObj());
    expectFailure({"voxelize", "cube.obj", "-o"}, 2, {"--output", "FILE.vdb"});
}

TEST_F(CliTest, MissingOutputOption) {
    sandbox.write("cube.obj", cubeObj());
    expectFailure({"voxelize", "cube.obj"}, 2, {"--output"});
}

TEST_F(CliTest, VoxelWithTwoNumbers) {
    sandbox.write("cube.obj", cubeObj());
    expectFailure({"voxelize", "--voxel", "0.1,0.1", "cube.obj", "-o", "out.vdb"}, 2,
                  {"--voxel", "0.1,0.1", "3"});
}

TEST_F(CliTest, VoxelNegative) {
    sandbox.write("cube.obj", cubeObj());
    expectFailure({"voxelize", "--voxel", "-0.1,0.1,0.1", "cube.obj", "-o", "out.vdb"}, 2,
                  {"--voxel", "positive"});
}

TEST_F(CliTest, VoxelNotANumber) {
    sandbox.write("cube.obj", cubeObj());
    expectFailure({"voxelize", "--voxel", "abc", "cube.obj", "-o", "out.vdb"}, 2,
                  {"--voxel", "'abc'", "not a number"});
}

TEST_F(CliTest, UsageErrorsComeBeforeReadingInputs) {
    // Phase 1 checks the whole command line: a bad --voxel is reported as such (exit 2) even
    // though the mesh does not exist either.
    expectFailure({"voxelize", "--voxel", "abc", "missing.obj", "-o", "out.vdb"}, 2, {"--voxel"});
}

TEST_F(CliTest, ThreadsZero) {
    sandbox.write("cube.obj", cubeObj());
    expectFailure({"voxelize", "--threads", "0", "--voxel", kVoxel, "cube.obj", "-o", "out.vdb"}, 2,
                  {"--threads", "at least 1"});
}

TEST_F(CliTest, ScaleAndSizeTogether) {
    sandbox.write("cube.obj", cubeObj());
    expectFailure(
        {"voxelize", "--scale", "2", "--size", "3", "--voxel", kVoxel, "cube.obj", "-o", "out.vdb"},
        2, {"--scale", "--size"});
}

// ---- Help and version: exit 0, on stdout ----

TEST_F(CliTest, Version) {
    const CliResult r = expectSuccess({"--version"});
    EXPECT_TRUE(std::regex_search(r.out, std::regex(R"(^metamer \d+\.\d+)"))) << r.out;
    EXPECT_EQ(r.err, "");
}

TEST_F(CliTest, HelpListsTheTools) {
    const CliResult r = expectSuccess({"help"});
    EXPECT_CONTAINS(r.out, "voxelize");
    EXPECT_CONTAINS(r.out, "info");
    EXPECT_CONTAINS(r.out, "--version");
    EXPECT_EQ(r.err, "");
}

TEST_F(CliTest, HelpVoxelizeListsEveryOption) {
    const CliResult r = expectSuccess({"help", "voxelize"});
    EXPECT_EQ(r.err, "");
    EXPECT_CONTAINS(r.out, "Usage: metamer voxelize");
    for (const char* option : {"-o, --output", "--voxel X,Y,Z", "--scale", "--size",
                               "--merge-parts", "--missing-texture", "-v, --verbose", "-q, --quiet",
                               "--threads N", "--report FILE.json", "-h, --help"})
        EXPECT_CONTAINS(r.out, option);
    EXPECT_CONTAINS(r.out, "Exit status");
}

TEST_F(CliTest, ToolHelpOptionEqualsHelpTool) {
    const CliResult a = expectSuccess({"voxelize", "--help"});
    const CliResult b = expectSuccess({"help", "voxelize"});
    EXPECT_FALSE(a.out.empty());
    EXPECT_EQ(a.out, b.out);
    // --help wins over everything else on the line, even a broken command.
    const CliResult c = expectSuccess({"voxelize", "--voxel", "abc", "-h"});
    EXPECT_EQ(c.out, b.out);
}

TEST_F(CliTest, ManPage) {
    const CliResult r = expectSuccess({"help", "--man", "voxelize"});
    EXPECT_EQ(r.out.rfind(".TH", 0), 0u) << r.out.substr(0, 200);
    for (const char* section : {".SH NAME", ".SH SYNOPSIS", ".SH OPTIONS", ".SH EXIT STATUS"})
        EXPECT_CONTAINS(r.out, section);
    EXPECT_CONTAINS(r.out, "\\-\\-voxel");
    EXPECT_CONTAINS(r.out, "\\-\\-report");
    // No text line starts with the roff control character '\''.
    std::istringstream in(r.out);
    std::string line;
    while (std::getline(in, line))
        if (!line.empty() && line[0] == '\'') {
            ADD_FAILURE() << "stray roff control: " << line;
        }
    // groff parses it without a warning (-k: UTF-8 input, as man(1) gives it).
    if (fs::exists("/usr/bin/groff")) {
        sandbox.write("metamer-voxelize.1", r.out);
        const std::string log = (sandbox.dir() / "groff.txt").string();
        const std::string cmd = "/usr/bin/groff -k -man -Tutf8 -ww -z '" +
                                sandbox.path("metamer-voxelize.1").string() + "' > '" + log +
                                "' 2>&1";
        EXPECT_EQ(std::system(cmd.c_str()), 0);
        EXPECT_EQ(readFileText(log), "");
    }
}

// ---- Bad input: exit 1, the message names the file and the problem ----

TEST_F(CliTest, MissingMeshFile) {
    expectFailure({"voxelize", "--voxel", kVoxel, "nothere.obj", "-o", "out.vdb"}, 1,
                  {"nothere.obj", "no such file"});
}

TEST_F(CliTest, UnknownExtension) {
    sandbox.write("points.xyz", "1 2 3\n4 5 6\n");
    expectFailure({"voxelize", "--voxel", kVoxel, "points.xyz", "-o", "out.vdb"}, 1,
                  {"points.xyz", "extension", "xyz", ".obj", ".ply", ".stl"});
}

TEST_F(CliTest, EmptyFile) {
    sandbox.write("empty.obj", "");
    expectFailure({"voxelize", "--voxel", kVoxel, "empty.obj", "-o", "out.vdb"}, 1,
                  {"empty.obj", "empty"});
}

TEST_F(CliTest, TruncatedBinaryStl) {
    // 80-byte header, a count of 100 triangles, and only 2 of the 50-byte records.
    std::string stl(80, ' ');
    stl.replace(0, 10, "binary stl");
    const uint32_t count = 100;
    stl.append(reinterpret_cast<const char*>(&count), 4);
    const float tri[2][12] = {{0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0},
                              {0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 0}};
    for (const auto& t : tri) {
        stl.append(reinterpret_cast<const char*>(t), sizeof t);
        stl.append(2, '\0');
    }
    ASSERT_EQ(stl.size(), 84u + 2 * 50);
    sandbox.write("cut.stl", stl);
    expectFailure({"voxelize", "--voxel", kVoxel, "cut.stl", "-o", "out.vdb"}, 1,
                  {"cut.stl", "100", "truncated"});
}

TEST_F(CliTest, GarbageNamedPly) {
    std::string bytes;
    uint32_t x = 12345;
    for (int i = 0; i < 512; ++i) {
        x = x * 1664525u + 1013904223u;
        bytes += char(x >> 24);
    }
    sandbox.write("garbage.ply", bytes);
    expectFailure({"voxelize", "--voxel", kVoxel, "garbage.ply", "-o", "out.vdb"}, 1,
                  {"garbage.ply", "PLY"});
}

TEST_F(CliTest, ObjWithNanCoordinate) {
    // Line 1 is a comment, so the 5th vertex is on line 6.
    std::string obj = cubeObj();
    const std::string fifth = "v 0 0 2\n";
    const size_t at = obj.find(fifth);
    ASSERT_NE(at, std::string::npos);
    obj.replace(at, fifth.size(), "v 0 nan 2\n");
    sandbox.write("nan.obj", obj);
    expectFailure({"voxelize", "--voxel", kVoxel, "nan.obj", "-o", "out.vdb"}, 1,
                  {"nan.obj", "line 6", "nan"});
}

TEST_F(CliTest, ObjWithFaceIndexOutOfRange) {
    sandbox.write("range.obj", cubeObj() + "f 1 2 9\n"); // line 1 + 8 + 12 + 1 = 22
    expectFailure({"voxelize", "--voxel", kVoxel, "range.obj", "-o", "out.vdb"}, 1,
                  {"range.obj", "line 22", "9", "8 vertices"});
}

TEST_F(CliTest, ObjPointCloud) {
    std::string obj;
    for (int i = 0; i < 10; ++i)
        obj += "v " + std::to_string(i) + " 0 " + std::to_string(i * i) + "\n";
    sandbox.write("points.obj", obj);
    expectFailure({"voxelize", "--voxel", kVoxel, "points.obj", "-o", "out.vdb"}, 1,
                  {"points.obj", "no faces"});
}

/// The cube with texture coordinates and a material whose map_Kd names a missing file.
void writeTexturedCube(const CliSandbox& sandbox) {
    const TextMesh m = boxMesh({0, 0, 0}, {kCubeSide, kCubeSide, kCubeSide});
    std::string obj = "mtllib cube.mtl\n";
    for (const auto& p : m.positions)
        obj +=
            "v " + formatNumber(p[0]) + " " + formatNumber(p[1]) + " " + formatNumber(p[2]) + "\n";
    obj += "vt 0 0\nvt 1 0\nvt 1 1\nusemtl painted\n";
    for (const auto& t : m.triangles)
        obj += "f " + std::to_string(t[0] + 1) + "/1 " + std::to_string(t[1] + 1) + "/2 " +
               std::to_string(t[2] + 1) + "/3\n";
    sandbox.write("cube.obj", obj);
    sandbox.write("cube.mtl", "newmtl painted\nKd 1 1 1\nmap_Kd paint.png\n");
}

TEST_F(CliTest, MissingTexture) {
    writeTexturedCube(sandbox);
    expectFailure({"voxelize", "--voxel", kVoxel, "cube.obj", "-o", "out.vdb"}, 1,
                  {"cube.obj", "paint.png", "not found"});
}

TEST_F(CliTest, MissingTextureWithFallbackColour) {
    writeTexturedCube(sandbox);
    const CliResult r = expectSuccess({"voxelize", "--voxel", kVoxel, "--missing-texture",
                                       "1,0,0,1", "cube.obj", "-o", "out.vdb"});
    EXPECT_CONTAINS(r.err, "warning");
    EXPECT_CONTAINS(r.err, "paint.png");
    ASSERT_TRUE(sandbox.exists("out.vdb"));
    // Every surface voxel has the fallback colour (white Kd × red).
    const auto color = readGrid<openvdb::Vec3SGrid>(sandbox.path("out.vdb"), "color");
    ASSERT_TRUE(color);
    EXPECT_EQ(color->activeVoxelCount(), kCubeSurface);
    for (auto it = color->cbeginValueOn(); it; ++it) {
        EXPECT_NEAR((*it).x(), 1.0f, 1e-6f);
        EXPECT_NEAR((*it).y(), 0.0f, 1e-6f);
        EXPECT_NEAR((*it).z(), 0.0f, 1e-6f);
        if (::testing::Test::HasFailure()) break;
    }
}

TEST_F(CliTest, MissingTextureFallbackOutOfRange) {
    writeTexturedCube(sandbox);
    expectFailure({"voxelize", "--voxel", kVoxel, "--missing-texture", "1,1,2,1", "cube.obj", "-o",
                   "out.vdb"},
                  2, {"--missing-texture", "0..1"});
}

TEST_F(CliTest, SceneWithUnknownKey) {
    sandbox.write("cube.obj", cubeObj());
    sandbox.write("scene.json",
                  R"({"voxel": [0.1, 0.1, 0.1], "objects": [{"mesh": "cube.obj", "prority": 2}]})");
    expectFailure({"voxelize", "scene.json", "-o", "out.vdb"}, 1,
                  {"scene.json", "objects[0]", "'prority'", "did you mean 'priority'"});
}

TEST_F(CliTest, SceneWithWrongType) {
    sandbox.write("cube.obj", cubeObj());
    sandbox.write("scene.json", R"({"objects": [{"mesh": "cube.obj"},
                                                {"mesh": "cube.obj", "rgba": "red"}]})");
    expectFailure({"voxelize", "--voxel", kVoxel, "scene.json", "-o", "out.vdb"}, 1,
                  {"scene.json", "objects[1].rgba"});
}

TEST_F(CliTest, SceneWithMissingMesh) {
    sandbox.write("scene.json", R"({"objects": [{"mesh": "gone.obj"}]})");
    expectFailure({"voxelize", "--voxel", kVoxel, "scene.json", "-o", "out.vdb"}, 1, {"gone.obj"});
}

TEST_F(CliTest, ImpossibleMemoryIsRefusedBeforeWork) {
    sandbox.write("cube.obj", cubeObj());
    const CliResult r =
        expectFailure({"voxelize", "--size", "2000", "cube.obj", "-o", "out.vdb"}, 1, {"--voxel"});
    // The suggestion is a usable --voxel: three numbers, each coarser than the default voxel.
    std::smatch m;
    ASSERT_TRUE(std::regex_search(
        r.err, m, std::regex(R"(--voxel ([0-9.eE+-]+),([0-9.eE+-]+),([0-9.eE+-]+))")))
        << r.err;
    const double defaults[3] = {0.0423, 0.0847, 0.027};
    for (int a = 0; a < 3; ++a)
        EXPECT_GT(std::stod(m[a + 1]), defaults[a]) << r.err;
    // Refused from the estimate, not after trying: it stays small.
    EXPECT_LT(r.peakRssKb, 1024L * 1024) << "peak RSS " << r.peakRssKb << " KiB";
}

TEST_F(CliTest, InfoOnMissingFile) {
    expectFailure({"info", "nothere.vdb"}, 1, {"nothere.vdb", "no such file"});
}

TEST_F(CliTest, InfoOnNonVdbFile) {
    sandbox.write("cube.txt", cubeObj());
    expectFailure({"info", "cube.txt"}, 1, {"cube.txt", "VDB"});
}

TEST_F(CliTest, InfoOnMeshListsBodies) {
    sandbox.write("cube.obj", cubeObj());
    const CliResult r = expectSuccess({"info", "cube.obj"});
    EXPECT_CONTAINS(r.out, "body 1 'cube': 12 triangles");
    EXPECT_CONTAINS(r.out, "bodies: 1");
}

/// Writes cut.vdb: the first half of a real surface.vdb.
void writeTruncatedVdb(CliSandbox& sandbox) {
    sandbox.write("cube.obj", cubeObj());
    const CliResult r =
        sandbox.run({"voxelize", "-q", "--voxel", kVoxel, "cube.obj", "-o", "whole.vdb"});
    ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
    const std::string whole = sandbox.read("whole.vdb");
    sandbox.write("cut.vdb", whole.substr(0, whole.size() / 2));
}

TEST_F(CliTest, InfoOnTruncatedVdb) {
    ASSERT_NO_FATAL_FAILURE(writeTruncatedVdb(sandbox));
    const CliResult r = expectFailure({"info", "cut.vdb"}, 1, {"cut.vdb"});
    EXPECT_TRUE(contains(r.err, "truncated") || contains(r.err, "damaged")) << r.err;
}

TEST_F(CliTest, OutputIsAFolder) {
    sandbox.write("cube.obj", cubeObj());
    fs::create_directory(sandbox.path("out"));
    expectFailure({"voxelize", "--voxel", kVoxel, "cube.obj", "-o", "out"}, 1, {"out"});
}

TEST_F(CliTest, OutputFolderMissingIsRefusedBeforeWork) {
    sandbox.write("cube.obj", cubeObj());
    const CliResult r = expectFailure(
        {"voxelize", "-v", "--voxel", kVoxel, "cube.obj", "-o", "nodir/out.vdb"}, 1, {"nodir"});
    EXPECT_NOT_CONTAINS(r.err, "classify"); // -v prints each stage that ran
}

TEST_F(CliTest, ReportFolderMissingLeavesNoOutput) {
    sandbox.write("cube.obj", cubeObj());
    const CliResult r = expectFailure(
        {"voxelize", "--voxel", kVoxel, "cube.obj", "-o", "out.vdb", "--report", "nodir/r.json"}, 1,
        {"nodir"});
    EXPECT_FALSE(sandbox.exists("out.vdb"));
}

TEST_F(CliTest, OutputOverInputIsRefused) {
    sandbox.write("cube.obj", cubeObj());
    const auto before = sandbox.read("cube.obj");
    const CliResult r = sandbox.run({"voxelize", "--voxel", kVoxel, "cube.obj", "-o", "cube.obj"});
    EXPECT_TRUE(r.exited && (r.exitCode == 2 || r.exitCode == 1)) << r.describe();
    EXPECT_CONTAINS(r.err, "cube.obj");
    EXPECT_TRUE(sandbox.read("cube.obj") == before) << "cube.obj was overwritten";
}

TEST_F(CliTest, OutputDashIsStdoutOrRefused) {
    sandbox.write("cube.obj", cubeObj());
    const CliResult r = sandbox.run({"voxelize", "--voxel", kVoxel, "cube.obj", "-o", "-"});
    EXPECT_FALSE(sandbox.exists("-")) << "wrote a file named '-'";
    ASSERT_TRUE(r.exited) << r.describe();
    if (r.exitCode == 0) {
        EXPECT_EQ(r.out.substr(0, 4), " BDV") << "no VDB on stdout"; // OpenVDB's magic number
    } else {
        EXPECT_EQ(r.exitCode, 2) << r.describe();
    }
}

// ---- Successful runs ----

TEST_F(CliTest, VoxelizeCubeWithReportAndInfo) {
    sandbox.write("cube.obj", cubeObj());
    const CliResult v = expectSuccess(
        {"voxelize", "--voxel", kVoxel, "cube.obj", "-o", "out.vdb", "--report", "r.json"});
    EXPECT_EQ(v.out, "") << "voxelize writes a file: nothing on stdout";
    EXPECT_EQ(sandbox.files(), (std::set<std::string>{"cube.obj", "out.vdb", "r.json"}));

    const CliResult info = expectSuccess({"info", "out.vdb"});
    const auto objects = parseObjects(info.out);
    ASSERT_EQ(objects.size(), 1u) << info.out;
    EXPECT_EQ(objects[0].name, "cube");
    EXPECT_EQ(objects[0].id, 1);
    EXPECT_EQ(objects[0].owned, kCubeOwned);
    EXPECT_EQ(objects[0].surface, kCubeSurface);
    EXPECT_CONTAINS(info.out, "20 x 20 x 20 voxels");
    for (const char* grid : {"object", "surface", "color", "alpha"})
        EXPECT_TRUE(
            std::regex_search(info.out, std::regex(std::string(R"(\n\s+)") + grid + R"(\s)")))
            << grid << " in:\n"
            << info.out;

    const auto report = nlohmann::json::parse(sandbox.read("r.json"));
    EXPECT_EQ(report.at("tool"), "voxelize");
    ASSERT_TRUE(report.at("stage_seconds").is_object());
    for (const char* stage : {"read", "classify", "surface", "write"}) {
        ASSERT_TRUE(report["stage_seconds"].contains(stage)) << stage << ": " << report.dump(2);
        EXPECT_GE(report["stage_seconds"][stage].get<double>(), 0.0);
    }
    EXPECT_GT(report.at("counts").at("surface_voxels").get<uint64_t>(), 0u);
    EXPECT_EQ(report["counts"]["surface_voxels"].get<uint64_t>(), objects[0].surface);
    EXPECT_EQ(report["counts"]["owned_voxels"].get<uint64_t>(), objects[0].owned);
    EXPECT_EQ(report["counts"]["objects"].get<uint64_t>(), 1u);
    EXPECT_GT(report.at("peak_rss_bytes").get<uint64_t>(), 0u);
    EXPECT_EQ(report.at("outputs"), nlohmann::json::array({"out.vdb"}));
    EXPECT_EQ(report.at("inputs"), nlohmann::json::array({"cube.obj"}));
    const auto cmd = report.at("command_line");
    ASSERT_TRUE(cmd.is_array() && cmd.size() >= 2) << report.dump(2);
    EXPECT_EQ(cmd[0], "metamer");
    EXPECT_EQ(cmd[1], "voxelize");
}

TEST_F(CliTest, InfoWithReport) {
    sandbox.write("cube.obj", cubeObj());
    const CliResult quiet =
        expectSuccess({"voxelize", "-q", "--voxel", kVoxel, "cube.obj", "-o", "out.vdb"});
    EXPECT_EQ(quiet.out + quiet.err, "") << "-q prints nothing";
    expectSuccess({"info", "out.vdb", "--report", "info.json"});
    const auto report = nlohmann::json::parse(sandbox.read("info.json"));
    EXPECT_EQ(report.at("tool"), "info");
    EXPECT_EQ(report.at("counts").at("surface_voxels").get<uint64_t>(), kCubeSurface);
}

TEST_F(CliTest, SameCubeInEveryTextFormat) {
    const TextMesh cube = boxMesh({0, 0, 0}, {kCubeSide, kCubeSide, kCubeSide});
    sandbox.write("cube.obj", objText(cube));
    sandbox.write("cube.ply", plyText(cube));
    sandbox.write("cube.stl", stlText(cube));
    const std::vector<std::string> names = {"cube.obj", "cube.ply", "cube.stl"};
    std::vector<std::vector<std::string>> commands;
    for (const auto& n : names)
        commands.push_back({"voxelize", "--voxel", kVoxel, n, "-o", n + ".vdb"});
    const auto results = sandbox.runAll(commands);
    for (size_t k = 0; k < names.size(); ++k) {
        SCOPED_TRACE(names[k]);
        const CliResult& r = results[k];
        ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
        const auto objects = parseObjects(r.err); // voxelize's summary on stderr
        ASSERT_EQ(objects.size(), 1u) << r.err;
        EXPECT_EQ(objects[0].owned, kCubeOwned);
        EXPECT_EQ(objects[0].surface, kCubeSurface);
    }
}

/// Outer cube [0,4]^3 and inner cube [1,3]^3; at 0.1 mm voxels the inner owns 20^3 voxels.
void writeNestedCubes(const CliSandbox& sandbox) {
    sandbox.write("outer.obj", objText(boxMesh({0, 0, 0}, {4, 4, 4})));
    sandbox.write("inner.obj", objText(boxMesh({1, 1, 1}, {3, 3, 3})));
}

TEST_F(CliTest, NestedCubesInnerOwnsTheCentre) {
    writeNestedCubes(sandbox);
    expectSuccess({"voxelize", "--voxel", kVoxel, "outer.obj", "inner.obj", "-o", "out.vdb"});
    const CliResult info = expectSuccess({"info", "out.vdb"});
    const auto objects = parseObjects(info.out);
    ASSERT_EQ(objects.size(), 2u) << info.out;
    const ObjectLine* outer = findObject(objects, "outer");
    const ObjectLine* inner = findObject(objects, "inner");
    ASSERT_TRUE(outer && inner) << info.out;
    // Equal priorities: the smaller bounding box wins.
    EXPECT_EQ(inner->owned, 20u * 20 * 20);
    EXPECT_EQ(inner->surface, 20u * 20 * 20 - 18 * 18 * 18);
    EXPECT_EQ(outer->owned, 40u * 40 * 40 - 20 * 20 * 20);
    // The outer's surface is its outer shell only: its voxels next to the inner cube are still
    // inside its own solid.
    EXPECT_EQ(outer->surface, 40u * 40 * 40 - 38 * 38 * 38);

    const auto object = readGrid<openvdb::Int32Grid>(sandbox.path("out.vdb"), "object");
    ASSERT_TRUE(object);
    EXPECT_EQ(object->tree().getValue(openvdb::Coord(20, 20, 20)), inner->id);
    EXPECT_EQ(object->tree().getValue(openvdb::Coord(5, 5, 5)), outer->id);
    EXPECT_EQ(object->tree().getValue(openvdb::Coord(10, 10, 10)), inner->id);
    EXPECT_EQ(object->tree().getValue(openvdb::Coord(9, 10, 10)), outer->id);
}

TEST_F(CliTest, ScenePriorityNamesAndColour) {
    writeNestedCubes(sandbox);
    sandbox.write("scene/print.json", R"({
        "voxel": [0.1, 0.1, 0.1],
        "objects": [
            {"mesh": "../outer.obj", "name": "shell", "priority": 5, "rgba": [0, 0, 1, 1]},
            {"mesh": "../inner.obj", "name": "core"}
        ]})");
    expectSuccess({"voxelize", "scene/print.json", "-o", "out.vdb"});
    const CliResult info = expectSuccess({"info", "out.vdb"});
    const auto objects = parseObjects(info.out);
    const ObjectLine* shell = findObject(objects, "shell");
    const ObjectLine* core = findObject(objects, "core");
    ASSERT_TRUE(shell && core) << info.out;
    EXPECT_EQ(shell->priority, 5);
    // The higher priority owns all of its solid, the inner cube included.
    EXPECT_EQ(shell->owned, 40u * 40 * 40);
    EXPECT_EQ(core->owned, 0u);
    const auto object = readGrid<openvdb::Int32Grid>(sandbox.path("out.vdb"), "object");
    EXPECT_EQ(object->tree().getValue(openvdb::Coord(20, 20, 20)), shell->id);
    const auto color = readGrid<openvdb::Vec3SGrid>(sandbox.path("out.vdb"), "color");
    EXPECT_EQ(color->tree().getValue(openvdb::Coord(0, 20, 20)), openvdb::Vec3s(0, 0, 1));
}

TEST_F(CliTest, RealMeshesFromTestData) {
    const fs::path data = METAMER_TEST_DATA;
    const std::vector<std::string> files = {
        "meshes/vertex-color/cube_with_vertexcolors.obj",
        "meshes/textured/spot/spot_triangulated.obj",
        "meshes/textured/fuze/fuze.ply",
        "gltf/BoxVertexColors/BoxVertexColors.glb",
    };
    std::vector<std::string> present;
    std::vector<std::vector<std::string>> commands;
    for (const auto& f : files) {
        const fs::path p = data / f;
        if (!fs::exists(p)) continue;
        commands.push_back({"voxelize", "--size", "8", "--voxel", kVoxel, p.string(), "-o",
                            "out" + std::to_string(present.size()) + ".vdb"});
        present.push_back(f);
    }
    if (present.empty()) GTEST_SKIP() << "no meshes in " << data;
    const auto results = sandbox.runAll(commands);
    for (size_t k = 0; k < present.size(); ++k) {
        SCOPED_TRACE(present[k]);
        const CliResult& r = results[k];
        ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
        const auto objects = parseObjects(r.err);
        ASSERT_FALSE(objects.empty()) << r.err;
        for (const auto& o : objects)
            EXPECT_GT(o.surface, 0u) << o.name;
        EXPECT_TRUE(sandbox.exists("out" + std::to_string(k) + ".vdb"));
    }
}

// ---- Determinism ----

TEST_F(CliTest, ThreadCountDoesNotChangeTheBytes) {
    // Two objects, one nested (a solid grid), a curved surface: enough for the threads to split
    // work in different ways.
    const std::string outer = objText(boxMesh({0, 0, 0}, {6, 5, 4}));
    const std::string inner = objText(icosphereMesh(/*level=*/3, /*radius=*/1.7, {3, 2.5, 2}));
    // Each run in its own folder, so that the recorded command lines (-o out.vdb) are equal.
    CliSandbox other;
    std::vector<std::unique_ptr<CliProcess>> running;
    for (CliSandbox* s : {&sandbox, &other}) {
        s->write("outer.obj", outer);
        s->write("ball.obj", inner);
        running.push_back(s->start({"voxelize", "--threads", s == &sandbox ? "1" : "2", "--voxel",
                                    "0.05,0.06,0.04", "outer.obj", "ball.obj", "-o", "out.vdb"}));
    }
    for (auto& p : running) {
        const CliResult r = p->wait();
        ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
    }
    const std::string bytes[2] = {sandbox.read("out.vdb"), other.read("out.vdb")};
    ASSERT_GT(bytes[0].size(), 1000u);
    EXPECT_TRUE(bytes[0] == bytes[1]) << "sizes " << bytes[0].size() << " and " << bytes[1].size();
}

// ---- Interruption ----

TEST_F(CliTest, InterruptLeavesNothing) {
    sandbox.write("ball.obj", objText(icosphereMesh(/*level=*/6))); // 81,920 triangles
    const auto before = sandbox.files();
    auto p = sandbox.start({"voxelize", "--size", "60", "ball.obj", "-o", "out.vdb"});
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    ASSERT_FALSE(p->finished()) << "finished before the signal; make the mesh bigger";
    p->signal(SIGINT);
    const CliResult r = p->wait(/*timeoutSeconds=*/10);
    EXPECT_FALSE(r.timedOut) << "did not stop on SIGINT";
    EXPECT_FALSE(r.exited && r.exitCode == 0) << r.describe();
    if (!r.exited) {
        EXPECT_EQ(r.signal, SIGINT) << r.describe();
    }
    expectNothingNew(before);
}

TEST_F(CliTest, InterruptWhileWritingRemovesTheTemporary) {
    // A print whose write takes a fraction of a second: wait until the temporary appears, then
    // interrupt, so the cleanup of a half-written file is what is tested.
    sandbox.write("ball.obj", objText(icosphereMesh(/*level=*/5)));
    const auto before = sandbox.files();
    auto p = sandbox.start({"voxelize", "--size", "8", "ball.obj", "-o", "out.vdb"});
    bool sawTemporary = false;
    while (!p->finished() && p->elapsed() < 20) {
        for (const auto& e : fs::directory_iterator(sandbox.dir()))
            if (contains(e.path().filename().string(), ".out.vdb.partial-")) sawTemporary = true;
        if (sawTemporary) break;
        std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
    if (!sawTemporary) GTEST_SKIP() << "the write was too quick to catch";
    p->signal(SIGINT);
    const CliResult r = p->wait(/*timeoutSeconds=*/10);
    if (r.exited && r.exitCode == 0) GTEST_SKIP() << "finished before the signal arrived";
    EXPECT_FALSE(r.timedOut);
    if (!r.exited) {
        EXPECT_EQ(r.signal, SIGINT) << r.describe();
    }
    expectNothingNew(before);
}

// ---- Third-party tools read the output ----

TEST_F(CliTest, VdbPrintListsTheGrids) {
    if (!fs::exists("/usr/bin/vdb_print")) GTEST_SKIP() << "vdb_print is not installed";
    sandbox.write("cube.obj", cubeObj());
    expectSuccess({"voxelize", "-q", "--voxel", kVoxel, "cube.obj", "-o", "out.vdb"});
    const std::string out = (sandbox.dir() / "vdb_print.txt").string();
    const std::string cmd =
        "/usr/bin/vdb_print '" + sandbox.path("out.vdb").string() + "' > '" + out + "' 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << readFileText(out);
    const std::string text = readFileText(out);
    for (const char* grid : {"object", "surface", "color", "alpha"})
        EXPECT_TRUE(std::regex_search(text, std::regex(std::string("(^|\n)") + grid + R"(\s)")))
            << grid << " in:\n"
            << text;
    // 8000 voxels of the object grid, shown as "8KVox".
    EXPECT_CONTAINS(text, "8KVox");
}

} // namespace
