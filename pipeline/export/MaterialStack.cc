// Material volumes: the shared checks, the material table's JSON form, the slice-stack backend
// (manifest.json + one RGBA PNG per slice) and the public writer/reader front ends.
#include "MaterialBackends.h"
#include "Png.h"

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/core/Version.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <mutex>

namespace metamer {

namespace fs = std::filesystem;

namespace {

constexpr const char* kStackFormat = "metamer material slices";
constexpr const char* kSlicePattern = "slice_%06d.png";

std::string rgbaText(const std::array<uint8_t, 4>& c) {
    return "(" + std::to_string(c[0]) + ", " + std::to_string(c[1]) + ", " + std::to_string(c[2]) +
           ", " + std::to_string(c[3]) + ")";
}

} // namespace

std::string materialSliceFileName(int32_t z) {
    char name[64];
    std::snprintf(name, sizeof name, kSlicePattern, z);
    return name;
}

bool isMaterialVdbPath(const std::string& path) {
    return path == "-" || (path.size() >= 4 && path.compare(path.size() - 4, 4, ".vdb") == 0);
}

MaterialVolumeInfo halftoneOutputInfo(const LayeredHalftoner& halftoner, const Printer& printer,
                                      glm::ivec3 dims, glm::dvec3 voxelSize, glm::dvec3 originMm) {
    MaterialVolumeInfo info;
    info.dims = dims;
    info.voxelSize = voxelSize;
    info.originMm = originMm;
    for (const auto& m : printer.materials)
        info.materials.push_back({m.name, m.rgba});
    info.metadata = halftoner.metadata();
    info.metadata["printer"] = printer.toJson();
    return info;
}

void validateMaterialVolumeInfo(const MaterialVolumeInfo& info, const std::string& what) {
    if (info.dims.x <= 0 || info.dims.y <= 0 || info.dims.z <= 0)
        throw UsageError(what + ": the volume is empty (" + std::to_string(info.dims.x) + " x " +
                         std::to_string(info.dims.y) + " x " + std::to_string(info.dims.z) +
                         " voxels)");
    if (!(info.voxelSize.x > 0 && info.voxelSize.y > 0 && info.voxelSize.z > 0))
        throw UsageError(what + ": the voxel size must be positive");
    if (info.materials.empty() || info.materials.size() > 255)
        throw UsageError(what + ": a material table has 1 to 255 materials, not " +
                         std::to_string(info.materials.size()));
    if (!info.metadata.is_null() && !info.metadata.is_object())
        throw UsageError(what + ": metadata must be a JSON object");
    for (size_t i = 0; i < info.materials.size(); ++i) {
        const MaterialInfo& m = info.materials[i];
        if (m.name.empty())
            throw UsageError(what + ": material " + std::to_string(i + 1) + " has no name");
        if (m.rgba == std::array<uint8_t, 4>{0, 0, 0, 0})
            throw UsageError(what + ": material " + m.name +
                             " has display RGBA (0, 0, 0, 0), which means empty");
        for (size_t j = 0; j < i; ++j)
            if (info.materials[j].rgba == m.rgba)
                throw UsageError(what + ": materials " + info.materials[j].name + " and " + m.name +
                                 " share the display RGBA " + rgbaText(m.rgba) +
                                 "; slice images could not tell them apart");
    }
}

nlohmann::json materialsToJson(const std::vector<MaterialInfo>& materials) {
    nlohmann::json a = nlohmann::json::array();
    for (size_t i = 0; i < materials.size(); ++i)
        a.push_back({{"index", i + 1},
                     {"name", materials[i].name},
                     {"rgba",
                      {materials[i].rgba[0], materials[i].rgba[1], materials[i].rgba[2],
                       materials[i].rgba[3]}}});
    return a;
}

std::vector<MaterialInfo> materialsFromJson(const nlohmann::json& j, const std::string& where) {
    if (!j.is_array()) throw InputError(where + ": 'materials' must be an array");
    std::vector<MaterialInfo> out;
    for (size_t i = 0; i < j.size(); ++i) {
        const nlohmann::json& e = j[i];
        const std::string at = where + ": materials[" + std::to_string(i) + "]";
        if (!e.is_object() || !e.contains("index") || !e.contains("name") || !e.contains("rgba"))
            throw InputError(at + ": expected {index, name, rgba}");
        if (!e["index"].is_number_integer() || e["index"].get<int64_t>() != int64_t(i + 1))
            throw InputError(at + ": index must be " + std::to_string(i + 1) +
                             " (materials are numbered 1, 2, ... in table order)");
        if (!e["name"].is_string()) throw InputError(at + ": name must be a string");
        const nlohmann::json& c = e["rgba"];
        if (!c.is_array() || c.size() != 4)
            throw InputError(at + ": rgba must be 4 integers 0..255");
        MaterialInfo m;
        m.name = e["name"].get<std::string>();
        for (size_t k = 0; k < 4; ++k) {
            if (!c[k].is_number_integer() || c[k].get<int64_t>() < 0 || c[k].get<int64_t>() > 255)
                throw InputError(at + ": rgba must be 4 integers 0..255");
            m.rgba[k] = uint8_t(c[k].get<int>());
        }
        out.push_back(m);
    }
    return out;
}

namespace detail {

std::vector<uint32_t> materialRgbaTable(const MaterialVolumeInfo& info) {
    std::vector<uint32_t> table(256, 0u);
    for (size_t i = 0; i < info.materials.size(); ++i)
        table[i + 1] = packRgba(info.materials[i].rgba.data());
    return table;
}

namespace {

/// The slice-stack backend: every slice is its own PNG, so nothing is held between slices.
class StackSink final : public MaterialSink {
public:
    StackSink(const std::string& path, const MaterialVolumeInfo& info,
              const std::string& commandLine, int32_t zBegin, int32_t zEnd)
        : mOutput(fs::path(path).has_filename() ? path : fs::path(path).parent_path().string(),
                  /*directory=*/true),
          mInfo(info), mCommandLine(commandLine), mZBegin(zBegin), mZEnd(zEnd),
          mTable(materialRgbaTable(info)) {
        if (fs::exists(mOutput.finalPath()) && !fs::is_directory(mOutput.finalPath()))
            throw InputError("write material slices: " + mOutput.finalPath() +
                             " exists and is not a folder");
    }

    void write(int32_t z, const uint8_t* material) override {
        const size_t n = size_t(mInfo.dims.x) * size_t(mInfo.dims.y);
        std::vector<uint32_t> rgba(n);
        for (size_t p = 0; p < n; ++p)
            rgba[p] = mTable[material[p]]; // little-endian bytes
        const std::string file = (fs::path(mOutput.tempPath()) / materialSliceFileName(z)).string();
        writeRgbaPng(file, mInfo.dims.x, mInfo.dims.y,
                     reinterpret_cast<const uint8_t*>(rgba.data()), /*compressionLevel=*/1,
                     "write material slices");
    }

    void finish() override {
        nlohmann::ordered_json m;
        m["format"] = kStackFormat;
        m["version"] = kVersion;
        m["command_line"] = mCommandLine;
        m["size"] = {mInfo.dims.x, mInfo.dims.y, mInfo.dims.z};
        m["voxel_size_mm"] = {mInfo.voxelSize.x, mInfo.voxelSize.y, mInfo.voxelSize.z};
        m["origin_mm"] = {mInfo.originMm.x, mInfo.originMm.y, mInfo.originMm.z};
        m["materials"] = materialsToJson(mInfo.materials);
        m["slice_count"] = mZEnd - mZBegin;
        m["first_slice"] = mZBegin;
        m["last_slice"] = mZEnd - 1;
        m["slice_file_pattern"] = kSlicePattern;
        m["metadata"] = mInfo.metadata.is_null() ? nlohmann::json::object() : mInfo.metadata;
        const fs::path manifest = fs::path(mOutput.tempPath()) / "manifest.json";
        const std::string text = m.dump(2) + "\n";
        writeFileChecked(manifest.string(), text.data(), text.size(), "write material slices");
        mOutput.commit();
    }

private:
    AtomicOutput mOutput;
    MaterialVolumeInfo mInfo;
    std::string mCommandLine;
    int32_t mZBegin, mZEnd;
    std::vector<uint32_t> mTable;
};

glm::dvec3 vec3From(const nlohmann::json& j, const std::string& key, const std::string& where) {
    const nlohmann::json& v = j.at(key);
    if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() ||
        !v[2].is_number())
        throw InputError(where + ": '" + key + "' must be 3 numbers");
    return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
}

class StackSource final : public MaterialSource {
public:
    explicit StackSource(const std::string& path) : mFolder(path) {
        const fs::path manifest = mFolder / "manifest.json";
        const std::string where = "read material slices: " + manifest.string();
        std::ifstream f(manifest);
        if (!f)
            throw InputError("read material slices: " + path +
                             " is neither a material slice stack (no manifest.json) nor a .vdb");
        nlohmann::json m;
        try {
            m = nlohmann::json::parse(f);
        } catch (const nlohmann::json::exception& e) {
            throw InputError(where + ": not valid JSON: " + e.what());
        }
        try {
            if (!m.is_object() || m.value("format", std::string()) != kStackFormat)
                throw InputError(where + ": format is not \"" + std::string(kStackFormat) +
                                 "\" (a distance slice stack is not a material volume)");
            if (m.value("slice_file_pattern", std::string()) != kSlicePattern)
                throw InputError(where + ": slice_file_pattern must be \"" +
                                 std::string(kSlicePattern) + "\"");
            const glm::dvec3 size = vec3From(m, "size", where);
            info.dims = glm::ivec3(size);
            if (glm::dvec3(info.dims) != size)
                throw InputError(where + ": size must be 3 integers");
            info.voxelSize = vec3From(m, "voxel_size_mm", where);
            info.originMm = vec3From(m, "origin_mm", where);
            info.materials = materialsFromJson(m.at("materials"), where);
            info.metadata = m.value("metadata", nlohmann::json::object());
            commandLine = m.value("command_line", std::string());
            zBegin = m.at("first_slice").get<int32_t>();
            zEnd = m.at("last_slice").get<int32_t>() + 1;
        } catch (const nlohmann::json::exception& e) {
            throw InputError(where + ": " + e.what());
        }
        try {
            validateMaterialVolumeInfo(info, where);
        } catch (const UsageError& e) {
            throw InputError(e.what());
        }
        if (zBegin < 0 || zEnd > info.dims.z || zEnd <= zBegin)
            throw InputError(where + ": slices " + std::to_string(zBegin) + ".." +
                             std::to_string(zEnd - 1) + " do not lie in 0.." +
                             std::to_string(info.dims.z - 1));
        for (size_t i = 0; i < info.materials.size(); ++i)
            mColors.push_back(packRgba(info.materials[i].rgba.data()));
    }

    void read(int32_t z, uint8_t* out) const override {
        const int W = info.dims.x, H = info.dims.y;
        const std::string file = (mFolder / materialSliceFileName(z)).string();
        std::vector<uint32_t> rgba(size_t(W) * size_t(H));
        readRgbaPng(file, W, H, reinterpret_cast<uint8_t*>(rgba.data()), "read material slices");
        // Few materials and long runs: remember the last colour, search the table otherwise.
        uint32_t lastColor = 0;
        uint8_t lastIndex = 0;
        for (size_t p = 0; p < rgba.size(); ++p) {
            const uint32_t c = rgba[p];
            if (c != lastColor) {
                lastIndex = lookup(c, file, p);
                lastColor = c;
            }
            out[p] = lastIndex;
        }
    }

private:
    uint8_t lookup(uint32_t c, const std::string& file, size_t p) const {
        if (c == 0) return 0;
        for (size_t i = 0; i < mColors.size(); ++i)
            if (mColors[i] == c) return uint8_t(i + 1);
        throw InputError(fmt::format(
            "read material slices: {}: pixel ({}, {}) has colour ({}, {}, {}, {}), which is no "
            "material of the manifest and not empty (0, 0, 0, 0)",
            file, p % size_t(info.dims.x), p / size_t(info.dims.x), c & 255u, (c >> 8) & 255u,
            (c >> 16) & 255u, c >> 24));
    }

    fs::path mFolder;
    std::vector<uint32_t> mColors;
};

} // namespace

std::unique_ptr<MaterialSink> makeStackSink(const std::string& path, const MaterialVolumeInfo& info,
                                            const std::string& commandLine, int32_t zBegin,
                                            int32_t zEnd) {
    return std::make_unique<StackSink>(path, info, commandLine, zBegin, zEnd);
}

std::unique_ptr<MaterialSource> openStackSource(const std::string& path) {
    return std::make_unique<StackSource>(path);
}

} // namespace detail

// ---- MaterialSliceWriter -------------------------------------------------------------------

struct MaterialSliceWriter::Impl {
    MaterialVolumeInfo info;
    std::string path;
    int32_t zBegin = 0, zEnd = 0;
    std::unique_ptr<detail::MaterialSink> sink;
    std::mutex mutex;
    std::vector<uint8_t> received; // per z in [zBegin, zEnd)
    int64_t receivedCount = 0;
    bool finished = false;
};

MaterialSliceWriter::MaterialSliceWriter(const std::string& path, const MaterialVolumeInfo& info,
                                         const std::string& commandLine, bool previewGrids,
                                         int32_t zBegin, int32_t zEnd)
    : mImpl(std::make_unique<Impl>()) {
    validateMaterialVolumeInfo(info, "write materials " + path);
    if (zEnd < 0) zEnd = info.dims.z;
    if (zBegin < 0 || zEnd > info.dims.z || zEnd <= zBegin)
        throw UsageError("write materials " + path + ": slice range " + std::to_string(zBegin) +
                         ".." + std::to_string(zEnd) + " is not inside 0.." +
                         std::to_string(info.dims.z));
    mImpl->info = info;
    mImpl->path = path;
    mImpl->zBegin = zBegin;
    mImpl->zEnd = zEnd;
    mImpl->received.assign(size_t(zEnd - zBegin), 0);
    mImpl->sink = isMaterialVdbPath(path)
                      ? detail::makeVdbSink(path, info, commandLine, previewGrids, zBegin, zEnd)
                      : detail::makeStackSink(path, info, commandLine, zBegin, zEnd);
}

MaterialSliceWriter::~MaterialSliceWriter() = default;

const MaterialVolumeInfo& MaterialSliceWriter::info() const {
    return mImpl->info;
}

void MaterialSliceWriter::writeSlice(int32_t z, const uint8_t* material) {
    Impl& s = *mImpl;
    const std::string what = "write materials " + s.path + ": slice " + std::to_string(z);
    if (z < s.zBegin || z >= s.zEnd)
        throw Error(what + " is outside " + std::to_string(s.zBegin) + ".." +
                    std::to_string(s.zEnd - 1));
    {
        std::lock_guard<std::mutex> lock(s.mutex);
        if (s.finished) throw Error(what + ": the writer is finished");
        if (s.received[size_t(z - s.zBegin)]) throw Error(what + " was given twice");
        s.received[size_t(z - s.zBegin)] = 1;
    }
    const size_t n = size_t(s.info.dims.x) * size_t(s.info.dims.y);
    const uint8_t maxIndex = uint8_t(s.info.materials.size());
    const uint8_t top = n ? *std::max_element(material, material + n) : 0;
    if (top > maxIndex)
        throw Error(what + ": material index " + std::to_string(top) + " is not in the table (" +
                    std::to_string(maxIndex) + " materials)");
    s.sink->write(z, material);
    std::lock_guard<std::mutex> lock(s.mutex);
    ++s.receivedCount;
}

void MaterialSliceWriter::finish() {
    Impl& s = *mImpl;
    {
        std::lock_guard<std::mutex> lock(s.mutex);
        if (s.finished) return;
        if (s.receivedCount != int64_t(s.received.size())) {
            const auto missing = std::find(s.received.begin(), s.received.end(), 0);
            throw Error("write materials " + s.path + ": slice " +
                        std::to_string(s.zBegin + (missing - s.received.begin())) +
                        " was never written (" + std::to_string(s.receivedCount) + " of " +
                        std::to_string(s.received.size()) + " slices)");
        }
        s.finished = true;
    }
    s.sink->finish();
}

// ---- MaterialSliceReader -------------------------------------------------------------------

struct MaterialSliceReader::Impl {
    std::unique_ptr<detail::MaterialSource> source;
};

MaterialSliceReader::MaterialSliceReader(const std::string& path)
    : mImpl(std::make_unique<Impl>()) {
    if (path != "-" && !fs::exists(path))
        throw InputError("read materials: " + path + " does not exist");
    mImpl->source =
        isMaterialVdbPath(path) ? detail::openVdbSource(path) : detail::openStackSource(path);
}

MaterialSliceReader::~MaterialSliceReader() = default;

const MaterialVolumeInfo& MaterialSliceReader::info() const {
    return mImpl->source->info;
}
int32_t MaterialSliceReader::zBegin() const {
    return mImpl->source->zBegin;
}
int32_t MaterialSliceReader::zEnd() const {
    return mImpl->source->zEnd;
}
const std::string& MaterialSliceReader::commandLine() const {
    return mImpl->source->commandLine;
}

void MaterialSliceReader::readSlice(int32_t z, uint8_t* out) const {
    if (z < zBegin() || z >= zEnd())
        throw Error("read materials: slice " + std::to_string(z) + " is outside the stored " +
                    std::to_string(zBegin()) + ".." + std::to_string(zEnd() - 1));
    mImpl->source->read(z, out);
}

} // namespace metamer
