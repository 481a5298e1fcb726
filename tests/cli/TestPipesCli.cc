// Tools chained through pipes: `-` as a VDB input (standard input) and output (standard
// output), against the same chain through files.
#include "CliTestUtil.h"

#include <gtest/gtest.h>

#include <cstdlib>

using namespace metamer::test;

namespace {

/// Runs a shell command line in the sandbox's folder; its exit status.
int shell(const CliSandbox& sandbox, const std::string& line) {
    const std::string command =
        "cd '" + sandbox.dir().string() + "' && bash -o pipefail -c '" + line + "' 2> pipe.err";
    const int status = std::system(command.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/// The slice files of a material stack, by name.
std::map<std::string, std::string> slices(const CliSandbox& sandbox, const std::string& folder) {
    std::map<std::string, std::string> out;
    for (const auto& e : fs::directory_iterator(sandbox.path(folder)))
        if (e.path().extension() == ".png")
            out[e.path().filename().string()] = readFileText(e.path());
    return out;
}

} // namespace

TEST(PipesCli, AChainThroughPipesGivesTheSameSlicesAsThroughFiles) {
    CliSandbox sandbox;
    sandbox.write("box.obj", objText(boxMesh({0, 0, 0}, {2.0, 1.6, 1.8})));
    sandbox.write("ball.obj", objText(icosphereMesh(3, 0.5, {1.0, 0.8, 0.9})));
    const std::string bin = METAMER_BINARY;
    const std::string voxelize = bin + " voxelize -q --voxel 0.1,0.1,0.1 box.obj ball.obj";
    for (const auto& args : std::vector<std::vector<std::string>>{
             {"voxelize", "-q", "--voxel", "0.1,0.1,0.1", "box.obj", "ball.obj", "-o", "s.vdb"},
             {"distance", "-q", "s.vdb", "-o", "v.vdb"},
             {"separate", "-q", "v.vdb", "-o", "t.vdb"},
             {"halftone", "-q", "--seed", "3", "t.vdb", "-o", "files/"}}) {
        const CliResult r = sandbox.run(args);
        ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
    }
    ASSERT_EQ(shell(sandbox, voxelize + " -o - | " + bin + " distance -q - -o - | " + bin +
                                 " separate -q - -o - | " + bin +
                                 " halftone -q --seed 3 - -o piped/"),
              0)
        << sandbox.read("pipe.err");
    const auto a = slices(sandbox, "files"), b = slices(sandbox, "piped");
    ASSERT_FALSE(a.empty());
    EXPECT_EQ(a.size(), b.size());
    for (const auto& [name, bytes] : a) {
        ASSERT_TRUE(b.count(name)) << name;
        EXPECT_TRUE(b.at(name) == bytes) << name << " differs";
    }
    // Standard output carries the VDB only: the summary and progress go to standard error.
    ASSERT_EQ(shell(sandbox, voxelize + " -o - > out.vdb"), 0);
    const std::string head = sandbox.read("out.vdb").substr(0, 8);
    EXPECT_EQ(head.substr(0, 4), std::string("\x20\x42\x44\x56", 4)) << "not a VDB file";
}

TEST(PipesCli, AFailedStageWritesNothingToItsPipe) {
    CliSandbox sandbox;
    const std::string bin = METAMER_BINARY;
    // A damaged input: the error names it, and standard output stays empty.
    sandbox.write("bad.vdb", "not a vdb file at all");
    EXPECT_EQ(shell(sandbox, bin + " distance bad.vdb -o - > out.vdb"), 1);
    EXPECT_TRUE(sandbox.read("out.vdb").empty());
    EXPECT_TRUE(contains(sandbox.read("pipe.err"), "bad.vdb")) << sandbox.read("pipe.err");
    // An empty standard input is refused by name.
    EXPECT_EQ(shell(sandbox, bin + " distance - -o v.vdb < /dev/null"), 1);
    EXPECT_TRUE(contains(sandbox.read("pipe.err"), "standard input is empty"))
        << sandbox.read("pipe.err");
    EXPECT_FALSE(sandbox.exists("v.vdb"));
    // A folder output (a slice stack) cannot go to standard output.
    const CliResult r = sandbox.run({"print", "x.obj", "-o", "-"});
    EXPECT_EQ(r.exitCode, 2) << r.describe();
    EXPECT_TRUE(contains(r.err, "cannot go to standard output")) << r.describe();
}
