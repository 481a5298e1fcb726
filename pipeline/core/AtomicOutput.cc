#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <mutex>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

namespace metamer {

namespace fs = std::filesystem;

namespace {
// Pending temporaries, kept as fixed C strings so the signal handler can unlink them without
// allocating. A small fixed table is enough: a tool has a handful of outputs at once.
constexpr int kMaxPending = 64;
char sPending[kMaxPending][4096];
volatile sig_atomic_t sPendingUsed[kMaxPending];
std::mutex sPendingMutex;

int addPending(const std::string& path) {
    const std::lock_guard<std::mutex> lock(sPendingMutex);
    for (int i = 0; i < kMaxPending; ++i) {
        if (!sPendingUsed[i]) {
            std::strncpy(sPending[i], path.c_str(), sizeof(sPending[i]) - 1);
            sPending[i][sizeof(sPending[i]) - 1] = '\0';
            sPendingUsed[i] = 1;
            return i;
        }
    }
    return -1;
}

void removePending(const std::string& path) {
    const std::lock_guard<std::mutex> lock(sPendingMutex);
    for (int i = 0; i < kMaxPending; ++i)
        if (sPendingUsed[i] && path == sPending[i]) sPendingUsed[i] = 0;
}

void removeTree(const char* path) {
    // Best effort and async-signal-safe for files; folders are emptied one level deep, which is
    // how slice stacks are laid out.
    if (unlink(path) == 0) return;
    std::error_code ec;
    fs::remove_all(path, ec); // not strictly signal-safe; acceptable on the way out
}

// Removes ".NAME.partial-PID" siblings left by processes that no longer run (killed with
// SIGKILL, or a crash). A PID that runs (or that we may not signal: EPERM) keeps its temporary;
// a reused PID only delays the clean-up to a later run.
void removeStaleTemporaries(const fs::path& parent, const std::string& name) {
    const std::string prefix = "." + name + ".partial-";
    std::error_code ec;
    fs::directory_iterator it(parent, ec), end;
    std::vector<fs::path> stale;
    for (; !ec && it != end; it.increment(ec)) {
        const std::string f = it->path().filename().string();
        if (f.size() <= prefix.size() || f.compare(0, prefix.size(), prefix) != 0) continue;
        const std::string digits = f.substr(prefix.size());
        if (digits.size() > 9 ||
            !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
            continue;
        const pid_t pid = pid_t(std::stol(digits));
        if (pid <= 0 || pid == getpid()) continue;
        if (kill(pid, 0) == -1 && errno == ESRCH) stale.push_back(it->path());
    }
    for (const fs::path& p : stale)
        fs::remove_all(p, ec);
}

[[noreturn]] void writeFailed(const std::string& what, const std::string& why, int err) {
    throw InputError(what + ": " + why + (err ? std::string(": ") + std::strerror(err) : ""));
}

fs::path temporaryFolder() {
    const char* t = std::getenv("TMPDIR");
    return fs::path(t && *t ? t : "/tmp");
}

/// Copies everything readable from `from` to `to`; the bytes copied. On a failure, throws as
/// writeFailed(what, readWhy or writeWhy, errno); the descriptors stay open.
uint64_t copyAll(int from, int to, const std::string& what, const std::string& readWhy,
                 const std::string& writeWhy) {
    std::vector<char> buffer(size_t(1) << 20);
    uint64_t total = 0;
    while (true) {
        const ssize_t n = ::read(from, buffer.data(), buffer.size());
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) writeFailed(what, readWhy, errno);
        if (n == 0) return total;
        for (ssize_t done = 0; done < n;) {
            const ssize_t w = ::write(to, buffer.data() + done, size_t(n - done));
            if (w < 0 && errno == EINTR) continue;
            if (w <= 0) writeFailed(what, writeWhy, w < 0 ? errno : ENOSPC);
            done += w;
        }
        total += uint64_t(n);
    }
}

void copyToStandardOutput(const std::string& path) {
    const int in = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (in < 0) writeFailed("write standard output", "cannot reopen " + path, errno);
    try {
        copyAll(in, STDOUT_FILENO, "write standard output", "cannot read " + path,
                "the pipe or file took no more");
    } catch (...) {
        ::close(in);
        throw;
    }
    ::close(in);
}

/// Standard input's spooled copy: made once, removed when the process ends.
struct StandardInputCopy {
    std::mutex mutex;
    std::string path;
    ~StandardInputCopy() {
        if (path.empty()) return;
        std::error_code ec;
        fs::remove(path, ec);
        removePending(path);
    }
};
StandardInputCopy sStandardInput;

extern "C" void onInterrupt(int sig) {
    for (int i = 0; i < kMaxPending; ++i)
        if (sPendingUsed[i]) removeTree(sPending[i]);
    std::signal(sig, SIG_DFL);
    std::raise(sig);
}
} // namespace

AtomicOutput::AtomicOutput(std::string finalPath, bool directory)
    : mFinal(std::move(finalPath)), mDirectory(directory) {
    if (mFinal == "-") {
        if (mDirectory) throw InputError("write -: a folder output cannot go to standard output");
        mTemp =
            (temporaryFolder() / (".metamer-stdout.partial-" + std::to_string(getpid()))).string();
        addPending(mTemp);
        return;
    }
    const fs::path p(mFinal);
    const fs::path parent = p.has_parent_path() ? p.parent_path() : fs::path(".");
    if (!fs::is_directory(parent))
        throw InputError("write " + mFinal + ": folder " + parent.string() + " does not exist");
    if (::access(parent.c_str(), W_OK | X_OK) != 0)
        throw InputError("write " + mFinal + ": folder " + parent.string() +
                         " is not writable: " + std::strerror(errno));
    std::string name = p.filename().string();
    if (name.empty()) name = p.parent_path().filename().string();
    mTemp = (parent / ("." + name + ".partial-" + std::to_string(getpid()))).string();
    removeStaleTemporaries(parent, name);
    std::error_code ec;
    fs::remove_all(mTemp, ec);
    if (mDirectory && !fs::create_directory(mTemp, ec))
        throw InputError("write " + mFinal + ": cannot create " + mTemp + ": " + ec.message());
    addPending(mTemp);
}

AtomicOutput::~AtomicOutput() {
    if (mCommitted) return;
    std::error_code ec;
    fs::remove_all(mTemp, ec);
    removePending(mTemp);
}

void AtomicOutput::commit() {
    std::error_code ec;
    if (mFinal == "-") {
        copyToStandardOutput(mTemp);
        fs::remove(mTemp, ec);
        removePending(mTemp);
        mCommitted = true;
        return;
    }
    if (mDirectory && fs::exists(mFinal)) fs::remove_all(mFinal, ec);
    fs::rename(mTemp, mFinal, ec);
    if (ec) throw InputError("write " + mFinal + ": cannot rename temporary: " + ec.message());
    removePending(mTemp);
    mCommitted = true;
}

void writeFileChecked(const std::string& path, const void* data, size_t size,
                      const std::string& what) {
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (fd < 0) writeFailed(what, "cannot create " + path, errno);
    const char* p = static_cast<const char*>(data);
    size_t left = size;
    while (left > 0) {
        const ssize_t n = ::write(fd, p, std::min<size_t>(left, size_t(1) << 30));
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            const int err = n < 0 ? errno : ENOSPC;
            ::close(fd);
            writeFailed(what, "cannot write " + path, err);
        }
        p += n;
        left -= size_t(n);
    }
    // close() reports errors of deferred writes (NFS, quotas); a failed close loses data.
    if (::close(fd) != 0) writeFailed(what, "cannot finish " + path, errno);
    requireFileSize(path, size, what);
}

void writeFileAtomically(const std::string& path, std::string_view bytes, const std::string& what) {
    AtomicOutput out(path);
    writeFileChecked(out.tempPath(), bytes.data(), bytes.size(), what);
    out.commit();
}

void requireFileSize(const std::string& path, unsigned long long size, const std::string& what) {
    struct stat st;
    if (::stat(path.c_str(), &st) != 0) writeFailed(what, "cannot check " + path, errno);
    if ((unsigned long long)(st.st_size) != size)
        writeFailed(what,
                    path + " holds " + std::to_string(st.st_size) + " of " + std::to_string(size) +
                        " bytes (is the disk full?)",
                    0);
}

void installInterruptCleanup() {
    std::signal(SIGINT, onInterrupt);
    std::signal(SIGTERM, onInterrupt);
    std::signal(SIGHUP, onInterrupt);
}

std::string inputPath(const std::string& path) {
    if (path != "-") return path;
    const std::lock_guard<std::mutex> lock(sStandardInput.mutex);
    if (!sStandardInput.path.empty()) return sStandardInput.path;
    const std::string copy =
        (temporaryFolder() / (".metamer-stdin.partial-" + std::to_string(getpid()))).string();
    addPending(copy);
    const int out = ::open(copy.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    if (out < 0) writeFailed("read standard input", "cannot create " + copy, errno);
    uint64_t total = 0;
    try {
        total = copyAll(STDIN_FILENO, out, "read standard input", "cannot read",
                        "cannot copy it to " + copy);
    } catch (...) {
        ::close(out);
        std::error_code ec;
        fs::remove(copy, ec);
        throw;
    }
    if (::close(out) != 0) writeFailed("read standard input", "cannot close " + copy, errno);
    sStandardInput.path = copy;
    if (total == 0) throw InputError("-: standard input is empty");
    return copy;
}

bool isFolderOutput(const std::string& path, const std::string& fileExtension) {
    if (path == "-") return false;
    if (!path.empty() && path.back() == '/') return true;
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) return true;
    if (path.size() > fileExtension.size() &&
        path.compare(path.size() - fileExtension.size(), fileExtension.size(), fileExtension) == 0)
        return false;
    throw UsageError(path + ": give a FILE" + fileExtension +
                     " or a folder DIR/ (a trailing "
                     "slash or an existing folder)");
}

} // namespace metamer
