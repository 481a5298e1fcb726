/// @file Progress.h
/// @brief A progress line with ETA for long stages, drawn only when stderr is a terminal.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <string>

namespace metamer {

/// Reports progress of one stage: total units of work, thread-safe increments. Draws at most a
/// few times a second; prints nothing when stderr is not a terminal or the run is quiet.
class Progress {
public:
    Progress(std::string stage, uint64_t total);
    ~Progress();
    Progress(const Progress&) = delete;
    Progress& operator=(const Progress&) = delete;

    /// Adds done units (thread-safe).
    void advance(uint64_t units = 1);
    /// Clears the line; called by the destructor too.
    void finish();

private:
    void draw(uint64_t done);

    std::string mStage;
    uint64_t mTotal;
    std::atomic<uint64_t> mDone{0};
    std::atomic<int64_t> mLastDrawMs{0};
    std::chrono::steady_clock::time_point mStart;
    bool mEnabled;
    bool mFinished = false;
};

} // namespace metamer
