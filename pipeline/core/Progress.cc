#include <metamer/core/Log.h>
#include <metamer/core/Progress.h>

#include <cstdio>
#include <unistd.h>

namespace metamer {

Progress::Progress(std::string stage, uint64_t total)
    : mStage(std::move(stage)), mTotal(total), mStart(std::chrono::steady_clock::now()),
      mEnabled(isatty(STDERR_FILENO) && verbosity() >= Verbosity::Normal && total > 0) {}

Progress::~Progress() {
    finish();
}

void Progress::advance(uint64_t units) {
    const uint64_t done = mDone.fetch_add(units) + units;
    if (!mEnabled) return;
    const int64_t nowMs = std::chrono::duration_cast<std::chrono::milliseconds>(
                              std::chrono::steady_clock::now() - mStart)
                              .count();
    int64_t last = mLastDrawMs.load();
    if (nowMs - last < 250 && done < mTotal) return;
    if (!mLastDrawMs.compare_exchange_strong(last, nowMs)) return; // another thread draws
    draw(done);
}

void Progress::draw(uint64_t done) {
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - mStart).count();
    const double fraction = mTotal ? double(done) / double(mTotal) : 1.0;
    const double eta = fraction > 0 ? seconds * (1.0 - fraction) / fraction : 0.0;
    std::fprintf(stderr, "\r%-12s %5.1f%%  %6.1fs elapsed  ETA %6.1fs ", mStage.c_str(),
                 100.0 * fraction, seconds, eta);
    std::fflush(stderr);
}

void Progress::finish() {
    if (mFinished) return;
    mFinished = true;
    if (mEnabled) {
        std::fprintf(stderr, "\r%70s\r", "");
        std::fflush(stderr);
    }
}

} // namespace metamer
