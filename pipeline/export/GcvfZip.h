// The .gcvf container, written the same way by GcvfWriter and gcvfMerge: entries stored (the
// PNGs are deflated already), a fixed time and mode, so the archive's bytes are a function of
// the entry names and contents alone.
#pragma once

#include <nlohmann/json.hpp>
#include <zip.h>

#include <cstdint>
#include <string>

namespace metamer {
namespace detail {

/// A zip archive being written to path (a temporary: the caller commits it). Entries are
/// added in the order they will appear; close() writes them, after which the buffers and
/// source archives given to add*() may go. Without close() the archive is discarded.
class GcvfZip {
public:
    /// what: the output named in messages.
    GcvfZip(const std::string& path, const std::string& what);
    ~GcvfZip();
    GcvfZip(const GcvfZip&) = delete;
    GcvfZip& operator=(const GcvfZip&) = delete;

    /// bytes must stay valid until close().
    void addBuffer(const std::string& name, const void* bytes, size_t size);
    void addFile(const std::string& name, const std::string& file);
    /// Entry index of source (open until close()), its content uncompressed and stored again.
    void addEntry(const std::string& name, zip_t* source, zip_uint64_t index);
    void close();

private:
    void add(const std::string& name, zip_source_t* src, const std::string& from);
    [[noreturn]] void fail(const std::string& what);
    zip_t* mZip = nullptr;
    std::string mWhat;
};

/// ConfigFile.xml of a job (or of the part holding layers start..start+count−1) from its
/// manifest.json object: dpi, layer thickness, size, background and the materials with their
/// voxel counts (those with none are left out: the printer loads what is listed).
std::string gcvfConfigXml(const nlohmann::ordered_json& manifest, int32_t start, int32_t count,
                          int maxColors);

} // namespace detail
} // namespace metamer
