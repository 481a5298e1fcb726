/// @file MaterialBackends.h
/// @brief Internal: the two storage forms behind MaterialSliceWriter / MaterialSliceReader.
#pragma once

#include <metamer/export/MaterialStack.h>

#include <memory>

namespace metamer {
namespace detail {

/// Receives validated slices (z in range, each once, indices in the table); thread-safe.
class MaterialSink {
public:
    virtual ~MaterialSink() = default;
    virtual void write(int32_t z, const uint8_t* material) = 0;
    virtual void finish() = 0;
};

std::unique_ptr<MaterialSink> makeStackSink(const std::string& path, const MaterialVolumeInfo& info,
                                            const std::string& commandLine, int32_t zBegin,
                                            int32_t zEnd);
std::unique_ptr<MaterialSink> makeVdbSink(const std::string& path, const MaterialVolumeInfo& info,
                                          const std::string& commandLine, bool previewGrids,
                                          int32_t zBegin, int32_t zEnd);

/// A stored material volume; read is thread-safe.
class MaterialSource {
public:
    virtual ~MaterialSource() = default;
    virtual void read(int32_t z, uint8_t* out) const = 0;
    MaterialVolumeInfo info;
    int32_t zBegin = 0, zEnd = 0;
    std::string commandLine;
};

std::unique_ptr<MaterialSource> openStackSource(const std::string& path);
std::unique_ptr<MaterialSource> openVdbSource(const std::string& path);

/// Display RGBA per material index (0 = empty = 0,0,0,0), packed as packRgba.
std::vector<uint32_t> materialRgbaTable(const MaterialVolumeInfo& info);

} // namespace detail
} // namespace metamer
