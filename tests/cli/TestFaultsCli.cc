// Faults while writing (issue 22): a full disk for every output kind, a read-only or missing
// output folder, one path given for two outputs, thread counts at the edges, temporaries of
// killed runs, damaged VDB inputs under a memory cap, `kill -9` at random points of print and
// merge, a print under an address-space cap, and inputs that change during a run. Each run must end
// with a clear message and a non-zero status, or succeed, and never leave an output that looks
// complete.
#include "../export/ExportTestUtil.h"
#include "CliTestUtil.h"

#include <metamer/export/MaterialStack.h>

#include <gtest/gtest.h>

#include <sys/mount.h>
#include <sys/statvfs.h>

#include <random>

namespace metamer {
namespace test {
namespace {

/// A small tmpfs mounted on dir (root only: CI runs as root); unmounted on destruction.
class SmallDisk {
public:
    SmallDisk(const fs::path& dir, const std::string& options) : mDir(dir) {
        fs::create_directories(dir);
        mMounted = ::mount("tmpfs", dir.c_str(), "tmpfs", 0, options.c_str()) == 0;
    }
    ~SmallDisk() {
        if (mMounted) ::umount2(mDir.c_str(), MNT_DETACH);
    }
    bool mounted() const { return mMounted; }

    /// Fills the disk until `left` bytes remain (a filler file).
    void fillLeaving(uint64_t left) {
        struct statvfs st {};
        ASSERT_EQ(::statvfs(mDir.c_str(), &st), 0);
        const uint64_t free = uint64_t(st.f_bavail) * st.f_frsize;
        ASSERT_GT(free, left);
        writeFileText(mDir / "filler", std::string(size_t(free - left), 'f'));
    }
    uint64_t freeBytes() const {
        struct statvfs st {};
        ::statvfs(mDir.c_str(), &st);
        return uint64_t(st.f_bavail) * st.f_frsize;
    }

private:
    fs::path mDir;
    bool mMounted = false;
};

class FaultsCli : public ::testing::Test {
protected:
    void SetUp() override {
        box.write("box.obj", objText(boxMesh({0, 0, 0}, {2.0, 1.6, 1.8})));
        box.write("ball.obj", objText(icosphereMesh(3, 0.5, {1.0, 0.8, 0.9})));
        const CliResult r = box.run({"voxelize", "-q", "--voxel", "0.05,0.05,0.05", "box.obj",
                                     "ball.obj", "-o", "surface.vdb"});
        ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
    }
    /// Entries of a folder (hidden ones included).
    std::set<std::string> entries(const std::string& dir) const {
        std::set<std::string> names;
        for (const auto& e : fs::directory_iterator(box.path(dir)))
            names.insert(e.path().filename().string());
        return names;
    }
    CliSandbox box;
};

void expectRefused(const CliResult& r, int code, const std::string& part) {
    EXPECT_TRUE(r.exited && r.exitCode == code) << r.describe();
    EXPECT_TRUE(contains(r.err, part)) << "expected '" << part << "' in:\n" << r.describe();
    EXPECT_FALSE(contains(r.err, "internal error")) << r.describe();
}

TEST_F(FaultsCli, AFullDiskFailsEveryOutputKindAndLeavesNothing) {
    SmallDisk disk(box.path("full"), "size=4m");
    if (!disk.mounted())
        GTEST_SKIP() << "cannot mount a tmpfs (needs root, as in CI): full-disk cases not run";
    // Inputs of the .gcvf, CGATS and ICC cases, made on the ordinary disk.
    const DenseMaterials d = randomMaterials({60, 40, 30}, {0.0423, 0.0847, 0.027}, 3);
    {
        MaterialSliceWriter w(box.path("stack").string(), d.info, "test");
        for (int32_t z = 0; z < d.info.dims.z; ++z)
            w.writeSlice(z, d.slice(z));
        w.finish();
    }
    ASSERT_EQ(box.run({"chart", "-q", "-o", "c.ti1"}).exitCode, 0);
    ASSERT_EQ(box.run({"simulate", "-q", "c.ti1", "-o", "m.ti3"}).exitCode, 0);
    ASSERT_EQ(box.run({"distance", "-q", "surface.vdb", "-o", "volume.vdb"}).exitCode, 0);

    const uint64_t left = 16 * 1024;
    disk.fillLeaving(left);
    struct Case {
        std::string kind;
        std::vector<std::string> args;
        std::string output;
        bool saysWhy; // the message gives the system's reason (ENOSPC)
    };
    const std::vector<Case> cases = {
        {"VDB", {"distance", "-q", "surface.vdb", "-o", "full/volume.vdb"}, "volume.vdb", true},
        {"slice stack", {"distance", "-q", "surface.vdb", "-o", "full/stack/"}, "stack", true},
        {".gcvf", {"export", "-q", "stack", "-o", "full/job.gcvf"}, "job.gcvf", true},
        {"CGATS", {"simulate", "-q", "c.ti1", "-o", "full/m.ti3"}, "m.ti3", true},
        {"ICC", {"profile", "-q", "m.ti3", "--grid", "5", "-o", "full/p.icc"}, "p.icc", true},
        {"report", {"info", "surface.vdb", "--report", "full/r.json"}, "r.json", true},
        // A volume.vdb through the profile (separateVolumeFile: writeVdbFile).
        {"separated VDB", {"separate", "-q", "volume.vdb", "-o", "full/sep.vdb"}, "sep.vdb", true},
        // The chart's printable layout: a folder of scene files and box meshes.
        {"chart layout",
         {"chart", "-q", "-o", "c2.ti1", "--layout", "full/layout/"},
         "layout",
         true},
    };
    std::vector<std::vector<std::string>> commands;
    for (const auto& c : cases)
        commands.push_back(c.args);
    const auto results = box.runAll(commands, 120);
    for (size_t i = 0; i < cases.size(); ++i) {
        SCOPED_TRACE(cases[i].kind);
        const CliResult& r = results[i];
        if (cases[i].kind == "report" && r.exitCode == 0) {
            // A report of a few KB may fit in what is left; then it must be complete.
            EXPECT_TRUE(contains(box.read("full/r.json"), "\"tool\"")) << box.read("full/r.json");
            continue;
        }
        EXPECT_TRUE(r.exited && r.exitCode == 1) << r.describe();
        if (cases[i].saysWhy) {
            EXPECT_TRUE(contains(r.err, "No space left") || contains(r.err, "disk full") ||
                        contains(r.err, "disk is full"))
                << r.describe();
        }
        EXPECT_TRUE(contains(r.err, cases[i].output)) << r.describe();
        EXPECT_FALSE(contains(r.err, "internal error")) << r.describe();
    }
    // Nothing but the filler (and a report that fitted) is left: no output, no temporary.
    std::set<std::string> left_behind = entries("full");
    left_behind.erase("filler");
    left_behind.erase("r.json");
    EXPECT_TRUE(left_behind.empty()) << joinNames(left_behind);
    // The same commands succeed with room: the failures were the disk's, and each output is
    // larger than what was left.
    fs::remove(box.path("full/filler"));
    for (size_t i = 0; i < 3; ++i) {
        SCOPED_TRACE(cases[i].kind);
        const CliResult r = box.run(cases[i].args, 120);
        ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
        uint64_t bytes = 0;
        const fs::path out = box.path("full/" + cases[i].output);
        if (fs::is_directory(out)) {
            for (const auto& e : fs::recursive_directory_iterator(out))
                if (e.is_regular_file()) bytes += e.file_size();
        } else {
            bytes = fs::file_size(out);
        }
        EXPECT_GT(bytes, left);
        fs::remove_all(out);
    }
}

TEST_F(FaultsCli, AReadOnlyOrMissingOutputFolderIsRefusedUpFront) {
    const bool root = ::geteuid() == 0;
    std::unique_ptr<SmallDisk> ro;
    if (root) {
        ro = std::make_unique<SmallDisk>(box.path("ro"), "size=1m");
        if (!ro->mounted()) GTEST_SKIP() << "cannot mount a tmpfs as root";
        ASSERT_EQ(
            ::mount("tmpfs", box.path("ro").c_str(), "tmpfs", MS_REMOUNT | MS_RDONLY, "size=1m"),
            0);
    } else {
        fs::create_directory(box.path("ro"));
        fs::permissions(box.path("ro"), fs::perms::owner_read | fs::perms::owner_exec);
    }
    const auto r = box.runAll({{"distance", "-q", "surface.vdb", "-o", "ro/volume.vdb"},
                               {"distance", "-q", "surface.vdb", "-o", "ro/stack/"},
                               {"info", "surface.vdb", "--report", "ro/r.json"},
                               {"distance", "-q", "surface.vdb", "-o", "none/volume.vdb"}});
    for (int i = 0; i < 3; ++i) {
        SCOPED_TRACE(i);
        EXPECT_TRUE(r[size_t(i)].exited && r[size_t(i)].exitCode == 1) << r[size_t(i)].describe();
        EXPECT_TRUE(contains(r[size_t(i)].err, "not writable") ||
                    contains(r[size_t(i)].err, "Read-only"))
            << r[size_t(i)].describe();
    }
    expectRefused(r[3], 1, "does not exist");
    EXPECT_TRUE(entries("ro").empty()) << joinNames(entries("ro"));
    if (!root) fs::permissions(box.path("ro"), fs::perms::owner_all);
}

TEST_F(FaultsCli, OnePathForTwoOutputsIsRefusedBeforeAnyWork) {
    fs::create_directory(box.path("sub"));
    const auto before = box.files();
    const auto r =
        box.runAll({{"distance", "surface.vdb", "-o", "out.vdb", "--report", "out.vdb"},
                    {"distance", "surface.vdb", "-o", "out.vdb", "--report", "./sub/../out.vdb"},
                    {"distance", "surface.vdb", "-o", "surface.vdb"},
                    {"chart", "-o", "c.ti1", "--layout", "c.ti1"}});
    expectRefused(r[0], 2, "is also the --output output");
    expectRefused(r[1], 2, "is also the --output output");
    expectRefused(r[2], 2, "is an input");
    expectRefused(r[3], 2, "is also the --output output");
    EXPECT_EQ(box.files(), before) << joinNames(newFiles(before, box.files()));
}

TEST_F(FaultsCli, ThreadCountsAtTheEdges) {
    const auto r = box.runAll({{"distance", "-q", "surface.vdb", "-o", "a.vdb", "--threads", "0"},
                               {"distance", "-q", "surface.vdb", "-o", "b.vdb", "--threads", "-3"},
                               {"distance", "-q", "surface.vdb", "-o", "c.vdb", "--threads", "x"}});
    expectRefused(r[0], 2, "--threads");
    expectRefused(r[1], 2, "--threads");
    expectRefused(r[2], 2, "--threads");
    // 1000 threads on 2 cores: the same bytes as one thread (the same output name both times:
    // the command line is part of the file).
    const CliResult one = box.run({"distance", "-q", "surface.vdb", "-o", "o/", "--threads", "1"});
    ASSERT_EQ(one.exitCode, 0) << one.describe();
    const std::string a = box.read("o/slice_000010.exr");
    const CliResult many =
        box.run({"distance", "-q", "surface.vdb", "-o", "o/", "--threads", "1000"}, 120);
    ASSERT_TRUE(many.exited && many.exitCode == 0) << many.describe();
    EXPECT_TRUE(a == box.read("o/slice_000010.exr"));
    EXPECT_GT(a.size(), 100u);
}

TEST_F(FaultsCli, SeparateRefusesADamagedVolumeBeforeLoadingIt) {
    ASSERT_EQ(box.run({"distance", "-q", "surface.vdb", "-o", "volume.vdb"}).exitCode, 0);
    const std::string good = box.read("volume.vdb");
    // Cut in the middle of the grids: the header and descriptors read, the data does not.
    box.write("cut.vdb", good.substr(0, good.size() * 2 / 3));
    const CliResult r = box.run({"separate", "-q", "cut.vdb", "-o", "sep.vdb"});
    expectRefused(r, 1, "cut.vdb");
    EXPECT_TRUE(contains(r.err, "damaged or truncated")) << r.describe();
    EXPECT_FALSE(box.exists("sep.vdb"));
    // The intact one separates, and the output reads back with its tone grids.
    const CliResult ok = box.run({"separate", "-q", "volume.vdb", "-o", "sep.vdb"});
    ASSERT_TRUE(ok.exited && ok.exitCode == 0) << ok.describe();
    const CliResult info = box.run({"info", "sep.vdb"});
    ASSERT_EQ(info.exitCode, 0) << info.describe();
    EXPECT_TRUE(contains(info.out, "tone_gamma")) << info.out;
}

/// A PID that ran and has ended (a child that exited at once).
pid_t deadPid() {
    const pid_t pid = ::fork();
    if (pid == 0) ::_exit(0);
    int status = 0;
    ::waitpid(pid, &status, 0);
    return pid;
}

TEST_F(FaultsCli, TemporariesOfKilledRunsAreRemovedByTheNextRun) {
    // A run killed with SIGKILL while it writes leaves its temporary...
    bool sawTemporary = false;
    for (int attempt = 0; attempt < 3 && !sawTemporary; ++attempt) {
        // A slice stack: its temporary folder exists for the whole run.
        auto p = box.start({"distance", "-q", "surface.vdb", "-o", "st/"});
        const std::string temp = ".st.partial-" + std::to_string(p->pid());
        while (!p->finished() && p->elapsed() < 30) {
            if (box.exists(temp)) {
                p->signal(SIGKILL);
                sawTemporary = true;
                break;
            }
            std::this_thread::sleep_for(std::chrono::microseconds(200));
        }
        p->wait();
        if (box.exists("st")) fs::remove_all(box.path("st"));
    }
    // ...and so does one of a process that is gone; one of a live process (this test) stays.
    const std::string dead = ".out.vdb.partial-" + std::to_string(deadPid());
    const std::string live = ".out.vdb.partial-" + std::to_string(::getpid());
    box.write(dead, "stale");
    box.write(live, "in use");
    fs::create_directory(box.path(".st.partial-" + std::to_string(deadPid())));
    box.write(".st.partial-" + std::to_string(deadPid()) + "/slice_000000.exr", "stale");
    const CliResult r = box.runAll({{"distance", "-q", "surface.vdb", "-o", "out.vdb"},
                                    {"distance", "-q", "surface.vdb", "-o", "st/"}})[0];
    ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
    std::set<std::string> partials;
    for (const auto& n : entries("."))
        if (contains(n, ".partial-")) partials.insert(n);
    EXPECT_EQ(partials, std::set<std::string>{live}) << joinNames(partials);
    EXPECT_GT(fs::file_size(box.path("out.vdb")), 1000u);
    if (!sawTemporary) std::cerr << "note: every run finished before its temporary was seen\n";
}

/// Single-byte changes of a surface.vdb given to `distance` under a 2 GB address-space cap:
/// each run exits 0 or 1 with a short message naming the file; none is killed, none reports
/// running out of memory. (On main before issue 22, 3 in 10 reached gigabytes.)
TEST_F(FaultsCli, DamagedVdbsAreRefusedWithinAMemoryCap) {
    const std::string good = box.read("surface.vdb");
    std::mt19937 rng(22);
    int refused = 0;
    for (int n = 0; n < 32; ++n) {
        std::string bad = good;
        const size_t at = rng() % bad.size();
        const unsigned char values[] = {0x00, 0xff, 0x7f, 0x80, (unsigned char)(rng())};
        bad[at] = char(values[rng() % 5]);
        box.write("m.vdb", bad);
        const std::string cmd = "cd '" + box.dir().string() + "' && ulimit -v 2000000 && exec '" +
                                METAMER_BINARY + "' distance -q m.vdb -o o.vdb >o.txt 2>e.txt";
        const int status = std::system(cmd.c_str());
        const std::string err = box.read("e.txt");
        SCOPED_TRACE("byte " + std::to_string(at) + " := " + std::to_string(int(bad[at])));
        ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status) << "\n" << err;
        const int code = WEXITSTATUS(status);
        ASSERT_TRUE(code == 0 || code == 1) << code << "\n" << err;
        if (code == 1) {
            ++refused;
            EXPECT_TRUE(contains(err, "m.vdb")) << err;
            EXPECT_FALSE(contains(err, "out of memory")) << err;
            EXPECT_FALSE(contains(err, "internal error")) << err;
            EXPECT_LT(err.size(), 1000u) << err;
        }
    }
    EXPECT_GT(refused, 6);
    // A truncated copy: `info` quotes no more than a short excerpt.
    box.write("t.vdb", good.substr(0, good.size() / 3));
    const CliResult t = box.run({"info", "t.vdb"});
    expectRefused(t, 1, "t.vdb");
    EXPECT_LT(t.err.size(), 1000u);
}

/// Entries of the sandbox folder with ".partial-" in their name (temporaries of AtomicOutput).
std::set<std::string> partialsIn(const CliSandbox& box) {
    std::set<std::string> names;
    for (const auto& e : fs::directory_iterator(box.dir()))
        if (contains(e.path().filename().string(), ".partial-"))
            names.insert(e.path().filename().string());
    return names;
}

/// Kills `args` with SIGKILL at `kills` seeded random moments within `seconds` (the time an
/// uninterrupted run took), then runs it to the end: the last run must succeed, write the bytes
/// of `expected`, and leave no temporary of the dead runs. A killed run must leave no `output`
/// that looks complete: either none, or (killed after it finished) the complete one.
void killAtRandomPoints(CliSandbox& box, const std::vector<std::string>& args,
                        const std::string& output, const std::string& expected, double seconds,
                        int kills, unsigned seed) {
    std::mt19937 rng(seed);
    int killedWhileRunning = 0;
    for (int k = 0; k < kills; ++k) {
        const double at = seconds * double(rng() % 1000) / 1000.0;
        SCOPED_TRACE("kill " + std::to_string(k) + " after " + std::to_string(at) + " s");
        auto p = box.start(args);
        while (!p->finished() && p->elapsed() < at)
            std::this_thread::sleep_for(std::chrono::milliseconds(1));
        const bool running = !p->finished();
        p->signal(SIGKILL);
        const CliResult r = p->wait();
        if (running && r.signal == SIGKILL) {
            ++killedWhileRunning;
            if (box.exists(output)) {
                // Only a run that had already renamed its output into place leaves one.
                EXPECT_TRUE(box.read(output) == expected) << output << " is not complete";
            }
        } else {
            ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
        }
        if (box.exists(output)) fs::remove_all(box.path(output));
    }
    const CliResult r = box.run(args, 300);
    ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
    EXPECT_TRUE(box.read(output) == expected) << "the run after the kills wrote other bytes";
    EXPECT_TRUE(partialsIn(box).empty()) << joinNames(partialsIn(box));
    EXPECT_GE(killedWhileRunning, 1) << "every run finished before its kill";
}

TEST(FaultsKill, KillNineAtRandomPointsOfPrintAndMerge) {
    CliSandbox box;
    box.write("skin.obj", objText(icosphereMesh(3, 1.0)));
    box.write("core.obj", objText(boxMesh({-0.35, -0.3, -0.4}, {0.3, 0.35, 0.4})));
    box.write("scene.json", "{\"size\": 3, \"objects\": ["
                            "{\"mesh\": \"skin.obj\", \"rgba\": [0.9, 0.75, 0.6, 0.3]},"
                            "{\"mesh\": \"core.obj\", \"cmykg\": [0.1, 0.7, 0.6, 0.0, 0.2]}]}");
    const std::vector<std::string> print = {"print", "-q", "scene.json", "--seed",
                                            "3",     "-o", "job.gcvf"};
    // The reference run, timed; two shards for merge.
    const CliResult ref = box.run(print, 300);
    ASSERT_TRUE(ref.exited && ref.exitCode == 0) << ref.describe();
    const std::string job = box.read("job.gcvf");
    ASSERT_GT(job.size(), 1000u);
    fs::remove(box.path("job.gcvf"));
    for (const auto& r : box.runAll(
             {{"print", "-q", "scene.json", "--seed", "3", "--slices", "0:64", "-o", "p0.gcvf"},
              {"print", "-q", "scene.json", "--seed", "3", "--slices", "64:", "-o", "p1.gcvf"}},
             300))
        ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
    const std::vector<std::string> merge = {"merge", "-q", "p0.gcvf", "p1.gcvf", "-o", "m.gcvf"};
    const CliResult mref = box.run(merge, 300);
    ASSERT_TRUE(mref.exited && mref.exitCode == 0) << mref.describe();
    EXPECT_TRUE(box.read("m.gcvf") == job) << "the merged shards differ from the single run";
    fs::remove(box.path("m.gcvf"));
    {
        SCOPED_TRACE("print");
        killAtRandomPoints(box, print, "job.gcvf", job, ref.seconds, 5, 22);
    }
    {
        SCOPED_TRACE("merge");
        killAtRandomPoints(box, merge, "m.gcvf", job, mref.seconds, 4, 23);
    }
}

// A print under an address-space cap (ulimit -v) a little above what it needs to start (the
// shared libraries map about 350 MB) and near `--dry-run`'s peak estimate: it must refuse up
// front or fail cleanly (exit 1 with a message), never die of a signal, and leave no output.
// DISABLED: on today's code a 400 MB cap makes TBB fail to start its worker threads inside
// LayeredHalftoner's constructor; the std::bad_alloc ends in std::terminate (exit 134). The fix
// belongs to pipeline/print (count RLIMIT_AS in the up-front memory check) and the halftoner;
// reported to the lead with this test as the reproducer.
TEST(FaultsMemory, PrintUnderAnAddressSpaceCapFailsCleanly) {
    CliSandbox box;
    box.write("t.obj", "v 0 0 0\nv 2 0 0\nv 0 2 0\nv 0 0 2\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
    const CliResult plan = box.run({"print", "t.obj", "--size", "10", "-o", "j.gcvf", "--dry-run"});
    ASSERT_EQ(plan.exitCode, 0) << plan.describe();
    ASSERT_TRUE(contains(plan.out + plan.err, "peak memory")) << plan.describe();
    // Below about 430 MB the process does not reach main(): the shared libraries' static
    // initialisers (OpenVDB's log4cplus starts a thread) fail first, which no code of ours runs
    // to catch.
    for (const int capMb : {450, 500, 550, 600}) {
        SCOPED_TRACE("ulimit -v " + std::to_string(capMb) + " MB");
        const std::string cmd = "cd '" + box.dir().string() + "' && ulimit -v " +
                                std::to_string(capMb * 1024) + " && exec '" + metamerBinary() +
                                "' print -q t.obj --size 10 -o j.gcvf >o.txt 2>e.txt";
        const int status = std::system(cmd.c_str());
        const std::string err = box.read("e.txt");
        ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status) << "\n" << err;
        const int code = WEXITSTATUS(status);
        EXPECT_TRUE(code == 0 || code == 1) << code << "\n" << err;
        if (code != 0) {
            EXPECT_FALSE(err.empty());
            EXPECT_FALSE(box.exists("j.gcvf"));
        }
        EXPECT_TRUE(partialsIn(box).empty() || code == 0) << joinNames(partialsIn(box));
        if (box.exists("j.gcvf")) fs::remove(box.path("j.gcvf"));
    }
}

// An input that changes while a run reads it: the mesh is rewritten (truncated, then garbage)
// while `voxelize` and `print` run. Each run must succeed with the old or the new content, or
// fail with a message naming the file; never crash, and never leave a partial output.
TEST(FaultsInputs, AnInputThatChangesDuringARunFailsCleanlyOrWins) {
    CliSandbox box;
    const std::string mesh = objText(icosphereMesh(4, 1.0));
    box.write("ball.obj", mesh);
    box.write("scene.json", "{\"size\": 12, \"objects\": [{\"mesh\": \"ball.obj\", "
                            "\"rgba\": [0.8, 0.3, 0.2, 1]}]}");
    const std::vector<std::vector<std::string>> commands = {
        {"voxelize", "-q", "--voxel", "0.05,0.05,0.05", "ball.obj", "-o", "s.vdb"},
        {"print", "-q", "scene.json", "-o", "j.gcvf"}};
    const std::vector<std::string> outputs = {"s.vdb", "j.gcvf"};
    std::mt19937 rng(7);
    for (size_t c = 0; c < commands.size(); ++c) {
        for (int round = 0; round < 3; ++round) {
            SCOPED_TRACE(commands[c][0] + " round " + std::to_string(round));
            box.write("ball.obj", mesh);
            auto p = box.start(commands[c]);
            std::this_thread::sleep_for(std::chrono::milliseconds(5 + rng() % 40));
            // Truncate in place (the reader may hold the file open), then write garbage.
            {
                std::ofstream trunc(box.path("ball.obj"), std::ios::binary | std::ios::trunc);
                trunc << mesh.substr(0, mesh.size() / 3);
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(rng() % 20));
            box.write("ball.obj", "v 1 2\nf 1 2 99999999999\n\xff\xfe garbage");
            const CliResult r = p->wait(300);
            ASSERT_TRUE(r.exited) << r.describe();
            EXPECT_TRUE(r.exitCode == 0 || r.exitCode == 1) << r.describe();
            if (r.exitCode == 1) {
                EXPECT_TRUE(contains(r.err, "ball.obj")) << r.describe();
                EXPECT_FALSE(box.exists(outputs[c])) << r.describe();
            }
            EXPECT_FALSE(contains(r.err, "internal error")) << r.describe();
            EXPECT_TRUE(partialsIn(box).empty()) << joinNames(partialsIn(box));
            if (box.exists(outputs[c])) fs::remove_all(box.path(outputs[c]));
        }
    }
}

} // namespace
} // namespace test
} // namespace metamer
