/// @file AtomicOutput.h
/// @brief Outputs appear complete or not at all (DESIGN §4).
///
/// An AtomicOutput reserves a temporary sibling path ("NAME.partial-PID"); the writer fills it,
/// then commit() renames it over the final path. If the object is destroyed without commit()
/// (an exception), or the process gets SIGINT/SIGTERM/SIGHUP, the temporary is removed, so a
/// failed or interrupted run never leaves a file that looks complete.
#pragma once

#include <string>

namespace metamer {

class AtomicOutput {
public:
    /// Reserves a temporary for finalPath (a file or, with directory=true, a folder).
    explicit AtomicOutput(std::string finalPath, bool directory = false);
    ~AtomicOutput();
    AtomicOutput(const AtomicOutput&) = delete;
    AtomicOutput& operator=(const AtomicOutput&) = delete;

    /// Where to write now.
    const std::string& tempPath() const { return mTemp; }
    const std::string& finalPath() const { return mFinal; }
    /// Renames the temporary to the final path (replacing what was there).
    void commit();

private:
    std::string mFinal;
    std::string mTemp;
    bool mDirectory;
    bool mCommitted = false;
};

/// Installs the SIGINT/SIGTERM/SIGHUP handlers that remove pending temporaries (the CLI calls
/// this once at start).
void installInterruptCleanup();

} // namespace metamer
