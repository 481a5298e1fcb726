/// @file AtomicOutput.h
/// @brief Outputs appear complete or not at all (docs/design.md §"Conventions").
///
/// An AtomicOutput reserves a temporary sibling path ("NAME.partial-PID"); the writer fills it,
/// then commit() renames it over the final path. If the object is destroyed without commit()
/// (an exception), or the process gets SIGINT/SIGTERM/SIGHUP, the temporary is removed, so a
/// failed or interrupted run never leaves a file that looks complete.
///
/// A process killed with SIGKILL cannot clean up; its temporary stays. The next AtomicOutput
/// for the same final path removes every ".NAME.partial-PID" sibling whose PID is no running
/// process on this host (see docs/reliability.md for folders shared between hosts).
///
/// Pipes: a file output named "-" is standard output. Its temporary lies in $TMPDIR (or
/// /tmp), and commit() copies it to standard output and removes it, so a failed run writes
/// nothing to the pipe. inputPath("-") is standard input, spooled once to a temporary file:
/// OpenVDB's delayed loading and the size pre-scan of hostile files need a file they can seek
/// in (OpenVDB's io::Stream would read every grid whole into memory).
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace metamer {

class AtomicOutput {
public:
    /// Reserves a temporary for finalPath (a file or, with directory=true, a folder); "-" is
    /// standard output (a file only).
    explicit AtomicOutput(std::string finalPath, bool directory = false);
    ~AtomicOutput();
    AtomicOutput(const AtomicOutput&) = delete;
    AtomicOutput& operator=(const AtomicOutput&) = delete;

    /// Where to write now.
    const std::string& tempPath() const { return mTemp; }
    const std::string& finalPath() const { return mFinal; }
    /// Renames the temporary to the final path (replacing what was there), or copies it to
    /// standard output.
    void commit();

private:
    std::string mFinal;
    std::string mTemp;
    bool mDirectory;
    bool mCommitted = false;
};

/// The file to open for an input path: path itself, or for "-" a temporary copy of standard
/// input (made on the first call, removed at exit or interrupt). Throws InputError if standard
/// input cannot be read or is empty.
std::string inputPath(const std::string& path);

/// Writes size bytes to path (created or truncated), checking every write and the close, and
/// that the file then holds exactly size bytes; a full disk or a failing device is an InputError
/// naming what (e.g. "write profile: out.icc") and the system's reason. For files inside an
/// AtomicOutput's temporary (a folder output), or the temporary itself.
void writeFileChecked(const std::string& path, const void* data, size_t size,
                      const std::string& what);

/// writeFileChecked through an AtomicOutput: path appears complete or not at all.
void writeFileAtomically(const std::string& path, std::string_view bytes, const std::string& what);

/// Checks that path holds exactly size bytes (a writer that cannot report its own errors, such
/// as a library writing through its own stream, is checked this way before the rename).
/// @throw InputError naming what otherwise.
void requireFileSize(const std::string& path, unsigned long long size, const std::string& what);

/// Whether an output path names a folder (a trailing '/' or an existing folder) or a file
/// ending in fileExtension (e.g. ".vdb"); one rule for every tool.
/// @throw UsageError for a path that is neither, naming it.
bool isFolderOutput(const std::string& path, const std::string& fileExtension);

/// Installs the SIGINT/SIGTERM/SIGHUP handlers that remove pending temporaries (the CLI calls
/// this once at start).
void installInterruptCleanup();

} // namespace metamer
