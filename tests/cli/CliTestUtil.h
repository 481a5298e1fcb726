// Helpers for end-to-end tests of the metamer command: run the real binary in a fresh folder,
// capture its exit status, stdout and stderr separately, and write small mesh files as text.
#pragma once

#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

extern char** environ;

namespace metamer {
namespace test {

namespace fs = std::filesystem;

/// How a run of the binary ended, and what it printed.
struct CliResult {
    bool exited = false;   ///< ended by exit() (else by a signal, or it was killed at timeout)
    int exitCode = -1;     ///< when exited
    int signal = 0;        ///< when ended by a signal
    bool timedOut = false; ///< killed because it ran too long
    double seconds = 0;    ///< wall-clock time from start to end
    long peakRssKb = 0;    ///< the child's peak resident set (getrusage's ru_maxrss), KiB
    std::string out;       ///< stdout
    std::string err;       ///< stderr

    /// For failure messages: "exit 1" or "signal 2", then both streams.
    std::string describe() const {
        std::string s =
            exited ? "exit " + std::to_string(exitCode) : "signal " + std::to_string(signal);
        if (timedOut) s += " (timed out)";
        return s + "\n--- stdout:\n" + out + "--- stderr:\n" + err;
    }
};

inline std::string readFileText(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

inline void writeFileText(const fs::path& path, const std::string& text) {
    std::ofstream out(path, std::ios::binary);
    out << text;
    if (!out) throw std::runtime_error("cannot write " + path.string());
}

/// The metamer command the CLI tests run: METAMER_BINARY, or the one the environment variable
/// METAMER_TEST_BINARY names (scripts/sanitize.sh --tests runs these tests on the sanitizer
/// build's command).
inline const std::string& metamerBinary() {
    static const std::string path = [] {
        const char* e = std::getenv("METAMER_TEST_BINARY");
        return std::string(e && *e ? e : METAMER_BINARY);
    }();
    return path;
}

/// A child process of the binary, started in a folder, stdout and stderr going to files.
class CliProcess {
public:
    /// captureStem: where stdout and stderr go (captureStem + ".stdout", ".stderr").
    CliProcess(const fs::path& workDir, const std::string& captureStem,
               const std::vector<std::string>& args)
        : mOutPath(captureStem + ".stdout"), mErrPath(captureStem + ".stderr") {
        std::vector<std::string> all;
        all.push_back(metamerBinary());
        all.insert(all.end(), args.begin(), args.end());
        std::vector<char*> argv;
        for (auto& a : all)
            argv.push_back(a.data());
        argv.push_back(nullptr);

        posix_spawn_file_actions_t actions;
        posix_spawn_file_actions_init(&actions);
        posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
        posix_spawn_file_actions_addopen(&actions, 1, mOutPath.c_str(),
                                         O_WRONLY | O_CREAT | O_TRUNC, 0644);
        posix_spawn_file_actions_addopen(&actions, 2, mErrPath.c_str(),
                                         O_WRONLY | O_CREAT | O_TRUNC, 0644);
        posix_spawn_file_actions_addchdir_np(&actions, workDir.c_str());
        // The test process may block or ignore signals (gtest does not, but a harness might);
        // the child starts with default dispositions so that SIGINT behaves as for a user.
        posix_spawnattr_t attr;
        posix_spawnattr_init(&attr);
        sigset_t none, all_signals;
        sigemptyset(&none);
        sigfillset(&all_signals);
        posix_spawnattr_setsigmask(&attr, &none);
        posix_spawnattr_setsigdefault(&attr, &all_signals);
        posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
        const int rc = posix_spawn(&mPid, argv[0], &actions, &attr, argv.data(), environ);
        posix_spawnattr_destroy(&attr);
        posix_spawn_file_actions_destroy(&actions);
        if (rc != 0) throw std::runtime_error("cannot start " + metamerBinary());
    }

    ~CliProcess() {
        if (mPid > 0) {
            ::kill(mPid, SIGKILL);
            int status = 0;
            ::waitpid(mPid, &status, 0);
        }
    }
    CliProcess(const CliProcess&) = delete;
    CliProcess& operator=(const CliProcess&) = delete;

    pid_t pid() const { return mPid; }

    /// Seconds since the child was started.
    double elapsed() const {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - mStart).count();
    }

    /// Whether the child has ended (reaping it; then wait() returns at once).
    bool finished() {
        if (mPid <= 0) return true;
        int status = 0;
        struct rusage usage {};
        const pid_t r = ::wait4(mPid, &status, WNOHANG, &usage);
        if (r == mPid) {
            record(status);
            mResult.peakRssKb = usage.ru_maxrss;
            return true;
        }
        return false;
    }

    void signal(int sig) const {
        if (mPid > 0) ::kill(mPid, sig);
    }

    /// Waits for the child, killing it after timeoutSeconds; returns what it did.
    CliResult wait(double timeoutSeconds = 60.0) {
        while (!finished()) {
            if (elapsed() > timeoutSeconds) {
                ::kill(mPid, SIGKILL);
                int status = 0;
                ::waitpid(mPid, &status, 0);
                record(status);
                mResult.timedOut = true;
                break;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
        }
        mResult.seconds = elapsed();
        mResult.out = readFileText(mOutPath);
        mResult.err = readFileText(mErrPath);
        return mResult;
    }

private:
    void record(int status) {
        mPid = -1;
        if (WIFEXITED(status)) {
            mResult.exited = true;
            mResult.exitCode = WEXITSTATUS(status);
        } else if (WIFSIGNALED(status)) {
            mResult.signal = WTERMSIG(status);
        }
    }

    pid_t mPid = -1;
    std::chrono::steady_clock::time_point mStart = std::chrono::steady_clock::now();
    fs::path mOutPath, mErrPath;
    CliResult mResult;
};

/// A fresh temporary folder in which the binary runs (its working directory). What the binary
/// prints is captured outside that folder, so that files() lists only what the test wrote and
/// what the binary left behind.
class CliSandbox {
public:
    CliSandbox() {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        std::string tmpl = (fs::temp_directory_path() /
                            ("metamer-cli-" + std::string(info ? info->name() : "x") + "-XXXXXX"))
                               .string();
        if (!::mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed for " + tmpl);
        mRoot = tmpl;
        fs::create_directory(mRoot / "work");
        fs::create_directory(mRoot / "capture");
    }
    ~CliSandbox() {
        std::error_code ec;
        if (!std::getenv("METAMER_KEEP_TEST_FILES")) fs::remove_all(mRoot, ec);
    }
    CliSandbox(const CliSandbox&) = delete;
    CliSandbox& operator=(const CliSandbox&) = delete;

    /// The binary's working directory.
    fs::path dir() const { return mRoot / "work"; }
    fs::path path(const std::string& relative) const { return dir() / relative; }

    /// Writes a file (creating its folders) relative to dir().
    fs::path write(const std::string& relative, const std::string& content) const {
        const fs::path p = path(relative);
        if (p.has_parent_path()) fs::create_directories(p.parent_path());
        writeFileText(p, content);
        return p;
    }
    std::string read(const std::string& relative) const { return readFileText(path(relative)); }
    bool exists(const std::string& relative) const { return fs::exists(path(relative)); }

    /// Every file and folder below dir(), as relative paths (hidden ones included).
    std::set<std::string> files() const {
        std::set<std::string> names;
        for (const auto& e : fs::recursive_directory_iterator(dir()))
            names.insert(fs::relative(e.path(), dir()).string());
        return names;
    }

    /// Runs the binary with args in dir() and waits for it.
    CliResult run(const std::vector<std::string>& args, double timeoutSeconds = 60.0) const {
        return start(args)->wait(timeoutSeconds);
    }

    /// Starts the binary with args in dir(), for tests that signal it or run several at once.
    std::unique_ptr<CliProcess> start(const std::vector<std::string>& args) const {
        const std::string stem = (mRoot / "capture" / std::to_string(mRuns++)).string();
        return std::make_unique<CliProcess>(dir(), stem, args);
    }

    /// Runs several commands at once (the binary's start-up is most of a small run's time) and
    /// returns their results in order.
    std::vector<CliResult> runAll(const std::vector<std::vector<std::string>>& commands,
                                  double timeoutSeconds = 60.0) const {
        std::vector<std::unique_ptr<CliProcess>> running;
        for (const auto& c : commands)
            running.push_back(start(c));
        std::vector<CliResult> results;
        for (auto& p : running)
            results.push_back(p->wait(timeoutSeconds));
        return results;
    }

private:
    fs::path mRoot;
    mutable int mRuns = 0;
};

inline bool contains(const std::string& text, const std::string& part) {
    return text.find(part) != std::string::npos;
}

/// Names in `after` that are not in `before` (outputs, or leftovers of a failed run).
inline std::set<std::string> newFiles(const std::set<std::string>& before,
                                      const std::set<std::string>& after) {
    std::set<std::string> extra;
    for (const auto& n : after)
        if (!before.count(n)) extra.insert(n);
    return extra;
}

inline std::string joinNames(const std::set<std::string>& names) {
    std::string s;
    for (const auto& n : names)
        s += (s.empty() ? "" : ", ") + n;
    return s.empty() ? "(none)" : s;
}

/// A command that must be refused: its arguments, its exit status and the words its message
/// must hold (the file, the option, the problem).
struct Refusal {
    std::vector<std::string> args;
    int exit;
    std::vector<std::string> words;
};

/// Runs the refusals side by side and checks each one's exit status and message, and that
/// none of them left a file behind.
inline void expectRefusals(const CliSandbox& box, const std::vector<Refusal>& cases) {
    const std::set<std::string> before = box.files();
    std::vector<std::vector<std::string>> commands;
    for (const Refusal& c : cases)
        commands.push_back(c.args);
    const std::vector<CliResult> results = box.runAll(commands);
    for (size_t i = 0; i < cases.size(); ++i) {
        EXPECT_EQ(results[i].exitCode, cases[i].exit) << results[i].describe();
        for (const std::string& w : cases[i].words)
            EXPECT_TRUE(contains(results[i].err, w)) << w << " missing in " << results[i].err;
    }
    EXPECT_EQ(joinNames(newFiles(before, box.files())), "(none)");
}

// ---- Meshes as text ----

struct TextMesh {
    std::vector<std::array<double, 3>> positions;
    std::vector<std::array<unsigned, 3>> triangles; ///< 0-based, counter-clockwise outward
};

/// An axis-aligned box [lo, hi] with outward triangles.
inline TextMesh boxMesh(const std::array<double, 3>& lo, const std::array<double, 3>& hi) {
    TextMesh m;
    for (int k = 0; k < 8; ++k)
        m.positions.push_back(
            {(k & 1) ? hi[0] : lo[0], (k & 2) ? hi[1] : lo[1], (k & 4) ? hi[2] : lo[2]});
    const unsigned quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                  {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) {
        m.triangles.push_back({q[0], q[1], q[2]});
        m.triangles.push_back({q[0], q[2], q[3]});
    }
    return m;
}

/// A unit icosphere subdivided `level` times (20 · 4^level triangles), scaled and moved.
inline TextMesh icosphereMesh(int level, double radius = 1.0,
                              const std::array<double, 3>& centre = {0, 0, 0}) {
    const double t = (1.0 + std::sqrt(5.0)) / 2.0;
    std::vector<std::array<double, 3>> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                            {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                            {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
    auto normalize = [](std::array<double, 3> p) {
        const double l = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
        return std::array<double, 3>{p[0] / l, p[1] / l, p[2] / l};
    };
    for (auto& p : v)
        p = normalize(p);
    std::vector<std::array<unsigned, 3>> f = {
        {0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
        {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
        {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
    for (int l = 0; l < level; ++l) {
        std::map<std::pair<unsigned, unsigned>, unsigned> mid;
        auto midpoint = [&](unsigned a, unsigned b) {
            const auto key = std::make_pair(std::min(a, b), std::max(a, b));
            const auto it = mid.find(key);
            if (it != mid.end()) return it->second;
            v.push_back(normalize({v[a][0] + v[b][0], v[a][1] + v[b][1], v[a][2] + v[b][2]}));
            return mid[key] = unsigned(v.size() - 1);
        };
        std::vector<std::array<unsigned, 3>> g;
        g.reserve(f.size() * 4);
        for (const auto& tri : f) {
            const unsigned a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]),
                           c = midpoint(tri[2], tri[0]);
            g.push_back({tri[0], a, c});
            g.push_back({tri[1], b, a});
            g.push_back({tri[2], c, b});
            g.push_back({a, b, c});
        }
        f.swap(g);
    }
    TextMesh m;
    for (const auto& p : v)
        m.positions.push_back(
            {centre[0] + radius * p[0], centre[1] + radius * p[1], centre[2] + radius * p[2]});
    m.triangles = f;
    return m;
}

inline std::string formatNumber(double x) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", x);
    return buf;
}

/// Wavefront OBJ text (1-based indices).
inline std::string objText(const TextMesh& m) {
    std::string s = "# generated by the CLI tests\n";
    for (const auto& p : m.positions)
        s += "v " + formatNumber(p[0]) + " " + formatNumber(p[1]) + " " + formatNumber(p[2]) + "\n";
    for (const auto& t : m.triangles)
        s += "f " + std::to_string(t[0] + 1) + " " + std::to_string(t[1] + 1) + " " +
             std::to_string(t[2] + 1) + "\n";
    return s;
}

/// ASCII PLY text.
inline std::string plyText(const TextMesh& m) {
    std::string s = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(m.positions.size()) +
                    "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
                    std::to_string(m.triangles.size()) +
                    "\nproperty list uchar int vertex_indices\nend_header\n";
    for (const auto& p : m.positions)
        s += formatNumber(p[0]) + " " + formatNumber(p[1]) + " " + formatNumber(p[2]) + "\n";
    for (const auto& t : m.triangles)
        s += "3 " + std::to_string(t[0]) + " " + std::to_string(t[1]) + " " + std::to_string(t[2]) +
             "\n";
    return s;
}

/// ASCII STL text.
inline std::string stlText(const TextMesh& m) {
    std::string s = "solid generated\n";
    for (const auto& t : m.triangles) {
        s += "facet normal 0 0 0\nouter loop\n";
        for (int k = 0; k < 3; ++k) {
            const auto& p = m.positions[t[k]];
            s += "vertex " + formatNumber(p[0]) + " " + formatNumber(p[1]) + " " +
                 formatNumber(p[2]) + "\n";
        }
        s += "endloop\nendfacet\n";
    }
    return s + "endsolid generated\n";
}

} // namespace test
} // namespace metamer
