#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>

#include <algorithm>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <mutex>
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

extern "C" void onInterrupt(int sig) {
    for (int i = 0; i < kMaxPending; ++i)
        if (sPendingUsed[i]) removeTree(sPending[i]);
    std::signal(sig, SIG_DFL);
    std::raise(sig);
}
} // namespace

AtomicOutput::AtomicOutput(std::string finalPath, bool directory)
    : mFinal(std::move(finalPath)), mDirectory(directory) {
    const fs::path p(mFinal);
    const fs::path parent = p.has_parent_path() ? p.parent_path() : fs::path(".");
    if (!fs::is_directory(parent))
        throw InputError("write " + mFinal + ": folder " + parent.string() + " does not exist");
    std::string name = p.filename().string();
    if (name.empty()) name = p.parent_path().filename().string();
    mTemp = (parent / ("." + name + ".partial-" + std::to_string(getpid()))).string();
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
    if (mDirectory && fs::exists(mFinal)) fs::remove_all(mFinal, ec);
    fs::rename(mTemp, mFinal, ec);
    if (ec) throw InputError("write " + mFinal + ": cannot rename temporary: " + ec.message());
    removePending(mTemp);
    mCommitted = true;
}

void installInterruptCleanup() {
    std::signal(SIGINT, onInterrupt);
    std::signal(SIGTERM, onInterrupt);
    std::signal(SIGHUP, onInterrupt);
}

} // namespace metamer
