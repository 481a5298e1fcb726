// Shards of a print and `metamer merge`: merged parts are byte-identical to a single run (zip
// and folder forms, cuts on and off the halftoner's bands, z resampled), every refusal names
// the files and writes nothing, a rerun shard repairs the job, and the sbatch script that
// `--dry-run --shards` writes makes the same job when its tasks are run.
#include "../cli/CliTestUtil.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <map>

namespace {

using namespace metamer::test;

/// A translucent sphere around a box with raw tones: 112 slices at 3 mm, 4 bands of 32.
void writeScene(const CliSandbox& box) {
    box.write("skin.obj", objText(icosphereMesh(3, 1.0)));
    box.write("core.obj", objText(boxMesh({-0.35, -0.3, -0.4}, {0.3, 0.35, 0.4})));
    box.write("scene.json", "{\"size\": 3, \"objects\": ["
                            "{\"mesh\": \"skin.obj\", \"rgba\": [0.9, 0.75, 0.6, 0.3]},"
                            "{\"mesh\": \"core.obj\", \"cmykg\": [0.1, 0.7, 0.6, 0.0, 0.2]}]}");
}

std::vector<std::string> printArgs(const std::vector<std::string>& extra) {
    std::vector<std::string> a = {"print", "scene.json", "--seed", "3"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
}

void runOk(const CliSandbox& box, const std::vector<std::vector<std::string>>& commands) {
    for (const CliResult& r : box.runAll(commands, 300))
        ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
}

/// Every file of a job folder, name → bytes.
std::map<std::string, std::string> folderFiles(const fs::path& dir) {
    std::map<std::string, std::string> files;
    for (const auto& e : fs::directory_iterator(dir))
        files[e.path().filename().string()] = readFileText(e.path());
    return files;
}

/// Runs a merge that must be refused: exit 1, a message naming every given part that
/// mustName lists and containing what, and no new file at all.
void expectRefused(const CliSandbox& box, const std::vector<std::string>& parts,
                   const std::vector<std::string>& mustName, const std::string& what,
                   const std::string& output = "job.gcvf") {
    const auto before = box.files();
    std::vector<std::string> args = {"merge"};
    args.insert(args.end(), parts.begin(), parts.end());
    args.push_back("-o");
    args.push_back(output);
    const CliResult r = box.run(args);
    ASSERT_TRUE(r.exited) << r.describe();
    EXPECT_EQ(r.exitCode, 1) << r.describe();
    EXPECT_TRUE(contains(r.err, what)) << "expected '" << what << "' in: " << r.err;
    for (const auto& name : mustName)
        EXPECT_TRUE(contains(r.err, name)) << "the message does not name " << name << ": " << r.err;
    EXPECT_TRUE(box.files() == before) << "left: " << joinNames(newFiles(before, box.files()));
}

TEST(ShardsCli, MergedShardsEqualASingleRunByteForByte) {
    CliSandbox box;
    writeScene(box);
    // Cuts on the bands (32, 64) and off them (45, 80): a shard computes from its band start,
    // so its layers are the full run's either way. One shard with another thread count.
    runOk(box, {printArgs({"-o", "full.gcvf"}), printArgs({"--slices", "0:32", "-o", "a-0.gcvf"}),
                printArgs({"--slices", "32:64", "--threads", "1", "-o", "a-1.gcvf"}),
                printArgs({"--slices", "64:", "-o", "a-2.gcvf"}),
                printArgs({"--slices", "0:45", "-o", "b-0.gcvf"}),
                printArgs({"--slices", "45:80", "-o", "b-1.gcvf"}),
                printArgs({"--slices", "80:112", "-o", "b-2.gcvf"})});
    const std::string full = box.read("full.gcvf");
    ASSERT_GT(full.size(), 1000u);
    // The parts are given out of order.
    runOk(box, {{"merge", "a-2.gcvf", "a-0.gcvf", "a-1.gcvf", "-o", "a.gcvf"},
                {"merge", "b-1.gcvf", "b-2.gcvf", "b-0.gcvf", "-o", "b.gcvf"},
                {"merge", "full.gcvf", "-o", "again.gcvf"}});
    EXPECT_TRUE(box.read("a.gcvf") == full) << "shards cut at bands differ from the single run";
    EXPECT_TRUE(box.read("b.gcvf") == full) << "shards cut between bands differ";
    EXPECT_TRUE(box.read("again.gcvf") == full) << "a single run merged alone differs";
    // A part is not the job: its layers alone, so the parts differ from the whole.
    EXPECT_LT(box.read("a-1.gcvf").size(), full.size() / 2);
}

TEST(ShardsCli, FolderPartsAndOutputsAndResampledLayers) {
    CliSandbox box;
    writeScene(box);
    // --layer 14 repeats or resamples the 27 µm slices into 14 µm layers (not a whole
    // ratio), so a part's layers are only the job's if the writer plans the whole job.
    runOk(box, {printArgs({"--layer", "14", "-o", "full/"}),
                printArgs({"--layer", "14", "-o", "full.gcvf"}),
                printArgs({"--layer", "14", "--slices", "0:50", "-o", "p0/"}),
                printArgs({"--layer", "14", "--slices", "50:112", "-o", "p1.gcvf"})});
    runOk(box, {{"merge", "p0/", "p1.gcvf", "-o", "merged/"},
                {"merge", "p1.gcvf", "p0", "-o", "merged.gcvf"}});
    const auto full = folderFiles(box.path("full"));
    const auto merged = folderFiles(box.path("merged"));
    ASSERT_GT(full.size(), 200u); // 112 slices × 27/14 layers, ConfigFile.xml, manifest.json
    EXPECT_EQ(full.size(), merged.size());
    for (const auto& [name, bytes] : full) {
        ASSERT_TRUE(merged.count(name)) << name << " is missing from the merged folder";
        EXPECT_TRUE(bytes == merged.at(name)) << name << " differs";
    }
    EXPECT_TRUE(box.read("merged.gcvf") == box.read("full.gcvf"));
    // The part's own ConfigFile.xml gives its layers' range in the job.
    const std::string config = box.read("p0/ConfigFile.xml");
    EXPECT_TRUE(contains(config, "<StartIndex>0</StartIndex>")) << config;
    EXPECT_FALSE(contains(config, "<NumberOfSlices>" + std::to_string(full.size() - 2))) << config;
}

TEST(ShardsCli, MergeRefusesPartsThatDoNotMakeOneJob) {
    CliSandbox box;
    writeScene(box);
    runOk(box, {printArgs({"--slices", "0:32", "-o", "p0.gcvf"}),
                printArgs({"--slices", "32:64", "-o", "p1.gcvf"}),
                printArgs({"--slices", "64:112", "-o", "p2.gcvf"}),
                printArgs({"--slices", "32:96", "-o", "wide.gcvf"}),
                printArgs({"--slices", "32:64", "--seed", "4", "-o", "seed4.gcvf"}),
                printArgs({"--slices", "32:64", "--layer", "14", "-o", "thin.gcvf"})});
    expectRefused(box, {"p0.gcvf", "wide.gcvf", "p2.gcvf"}, {"wide.gcvf", "p2.gcvf"}, "overlap");
    expectRefused(box, {"p0.gcvf", "p1.gcvf", "p1.gcvf", "p2.gcvf"}, {"p1.gcvf"}, "overlap");
    expectRefused(box, {"p0.gcvf", "p2.gcvf"}, {"p0.gcvf", "p2.gcvf"}, "slices 32..63 are missing");
    expectRefused(box, {"p1.gcvf", "p2.gcvf"}, {"p1.gcvf"}, "slices 0..31");
    expectRefused(box, {"p0.gcvf", "p1.gcvf"}, {"p1.gcvf"}, "slices 64..111");
    expectRefused(box, {"p0.gcvf", "seed4.gcvf", "p2.gcvf"}, {"p0.gcvf", "seed4.gcvf"},
                  "different inputs or settings");
    expectRefused(box, {"p0.gcvf", "thin.gcvf", "p2.gcvf"}, {"p0.gcvf", "thin.gcvf"},
                  "printer geometry");
    // Other inputs: the same options on a changed mesh file.
    box.write("core.obj", objText(boxMesh({-0.35, -0.3, -0.4}, {0.3, 0.35, 0.45})));
    runOk(box, {printArgs({"--slices", "32:64", "-o", "other.gcvf"})});
    expectRefused(box, {"p0.gcvf", "other.gcvf", "p2.gcvf"}, {"other.gcvf"},
                  "different inputs or settings");
    // A truncated part (a copy cut short, as a full disk or a kill during a copy leaves it).
    const std::string p1 = box.read("p1.gcvf");
    box.write("cut.gcvf", p1.substr(0, p1.size() * 2 / 3));
    expectRefused(box, {"p0.gcvf", "cut.gcvf", "p2.gcvf"}, {"cut.gcvf"}, "truncated");
    // A flipped byte inside a layer entry: the archive reads, the entry's CRC does not match.
    std::string flipped = p1;
    const size_t at = flipped.find("IDAT");
    ASSERT_NE(at, std::string::npos);
    flipped[at + 8] = char(flipped[at + 8] ^ 0x5a);
    box.write("flipped.gcvf", flipped);
    expectRefused(box, {"p0.gcvf", "flipped.gcvf", "p2.gcvf"}, {"flipped.gcvf"}, "damaged");
    expectRefused(box, {"p0.gcvf", "flipped.gcvf", "p2.gcvf"}, {"flipped.gcvf"}, "damaged", "job/");
    // Not a job, and a job folder without a part record (as metamer export writes them).
    box.write("text.gcvf", "not a zip\n");
    expectRefused(box, {"p0.gcvf", "text.gcvf"}, {"text.gcvf"}, "not a readable .gcvf");
    box.write("exported/manifest.json", "{\"format\": \"metamer grabcad voxel print\"}\n");
    box.write("exported/ConfigFile.xml", "<GCVF></GCVF>\n");
    expectRefused(box, {"exported/"}, {"exported"}, "no part record");
    // A folder output is refused the same way.
    expectRefused(box, {"p0.gcvf", "p2.gcvf"}, {"p0.gcvf"}, "missing", "job/");
}

TEST(ShardsCli, RerunningOneShardRepairsTheJob) {
    CliSandbox box;
    writeScene(box);
    runOk(box,
          {printArgs({"-o", "full.gcvf"}), printArgs({"--slices", "0:32", "-o", "part-0.gcvf"}),
           printArgs({"--slices", "32:64", "-o", "part-1.gcvf"}),
           printArgs({"--slices", "64:112", "-o", "part-2.gcvf"})});
    // A damaged part: merge refuses and writes nothing.
    const std::string p1 = box.read("part-1.gcvf");
    box.write("part-1.gcvf", p1.substr(0, p1.size() / 2));
    expectRefused(box, {"part-0.gcvf", "part-1.gcvf", "part-2.gcvf"}, {"part-1.gcvf"}, "truncated");
    // Running that shard again (as Slurm's requeue does) and merging again repairs it.
    runOk(box, {printArgs({"--slices", "32:64", "-o", "part-1.gcvf"})});
    runOk(box, {{"merge", "part-0.gcvf", "part-1.gcvf", "part-2.gcvf", "-o", "job.gcvf"}});
    EXPECT_TRUE(box.read("job.gcvf") == box.read("full.gcvf"));
}

TEST(ShardsCli, DryRunShardsPlanAndTheSbatchScriptMakeTheJob) {
    CliSandbox box;
    writeScene(box);
    const auto before = box.files();
    const CliResult plan = box.run(
        printArgs({"--dry-run", "--shards", "3", "--sbatch", "job.sbatch", "-o", "out/job.gcvf"}));
    // out/ does not exist: the dry run needs no output folder, the script names it.
    ASSERT_TRUE(plan.exited && plan.exitCode == 0) << plan.describe();
    // 112 slices = bands 0, 32, 64, 96: three shards at band starts, together the print.
    EXPECT_TRUE(contains(plan.out, " 0:32 ")) << plan.out;
    EXPECT_TRUE(contains(plan.out, " 32:64 ")) << plan.out;
    EXPECT_TRUE(contains(plan.out, " 64:112 ")) << plan.out;
    EXPECT_TRUE(contains(plan.out, " s ") && contains(plan.out, "MB")) << plan.out;
    const auto after = box.files();
    EXPECT_EQ(newFiles(before, after), std::set<std::string>{"job.sbatch"});
    const std::string script = box.read("job.sbatch");
    EXPECT_TRUE(contains(script, "#SBATCH --array=0-2\n")) << script;
    EXPECT_TRUE(contains(script, "#SBATCH --requeue\n")) << script;
    EXPECT_TRUE(contains(script, "--slices \"${ranges[$id]}\"")) << script;

    const CliResult tooMany = box.run(printArgs({"--dry-run", "--shards", "5", "-o", "j.gcvf"}));
    EXPECT_TRUE(tooMany.exited && tooMany.exitCode == 2) << tooMany.describe();
    EXPECT_TRUE(contains(tooMany.err, "at most 4 shards")) << tooMany.err;
    const CliResult noDry = box.run(printArgs({"--shards", "2", "-o", "j.gcvf"}));
    EXPECT_TRUE(noDry.exited && noDry.exitCode == 2) << noDry.describe();

    // The script's tasks, run as Slurm would run them (SLURM_ARRAY_TASK_ID set; the Slurm
    // flow itself is tests/scheduler/slurm_array.sh), then merged, give the single run.
    fs::create_directory(box.path("out"));
    // A killed earlier run's temporary, which the task must clear.
    box.write("out/.part-1.gcvf.partial-99999", "stale");
    for (int task = 0; task < 3; ++task) {
        const std::string cmd = "cd '" + box.dir().string() +
                                "' && SLURM_ARRAY_TASK_ID=" + std::to_string(task) +
                                " bash job.sbatch >/dev/null 2>&1";
        ASSERT_EQ(std::system(cmd.c_str()), 0) << "task " << task;
    }
    EXPECT_FALSE(box.exists("out/.part-1.gcvf.partial-99999"));
    runOk(box,
          {{"merge", "out/part-2.gcvf", "out/part-0.gcvf", "out/part-1.gcvf", "-o", "out/job.gcvf"},
           printArgs({"-o", "full.gcvf"})});
    EXPECT_TRUE(box.read("out/job.gcvf") == box.read("full.gcvf"));
}

} // namespace
