// The .gcvf container, written the same way by GcvfWriter and gcvfMerge: entries stored (the
// PNGs are deflated already), a fixed time and mode, so the archive's bytes are a function of
// the entry names and contents alone.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>

namespace metamer {
namespace detail {

/// A zip archive written as it goes, to path (a temporary: the caller commits it): each entry
/// goes to the file when it is added, so a job's layers leave memory as they come and nothing
/// is staged. Entries are stored, in the order they are added, and the central directory at
/// close() lists them in that order. Without close() the file holds what was added so far and
/// must be discarded (the caller's temporary output removes it). Not thread-safe.
///
/// Written with minizip (Debian's libminizip, zlib's contrib), not libzip: libzip writes an
/// archive only in zip_close, from sources that must all stay readable until then, so every
/// layer of a job would wait in memory or in a staging file.
class GcvfZip {
public:
    /// what: the output named in messages.
    GcvfZip(const std::string& path, const std::string& what);
    ~GcvfZip();
    GcvfZip(const GcvfZip&) = delete;
    GcvfZip& operator=(const GcvfZip&) = delete;

    /// Writes one entry; bytes may go when it returns. Throws Error (naming the output and
    /// the entry) if it cannot be written, e.g. on a full disk.
    void add(const std::string& name, const void* bytes, size_t size);
    /// Writes the central directory and closes the file, checking both.
    void close();

private:
    void* mZip = nullptr; // minizip's zipFile
    std::string mPath, mWhat;
};

/// ConfigFile.xml of a job (or of the part holding layers start..start+count−1) from its
/// manifest.json object: dpi, layer thickness, size, background and the materials with their
/// voxel counts (those with none are left out: the printer loads what is listed).
std::string gcvfConfigXml(const nlohmann::ordered_json& manifest, int32_t start, int32_t count,
                          int maxColors);

} // namespace detail
} // namespace metamer
