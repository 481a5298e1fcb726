// GrabCAD Voxel Print jobs: plan (resampling, padding), per-slice colouring and PNG encoding,
// ConfigFile.xml / manifest.json, and the zip container written as layers come (GcvfZip).
#include "GcvfZip.h"
#include "MaterialBackends.h"
#include "Png.h"

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/core/Progress.h>
#include <metamer/core/Version.h>
#include <metamer/export/GcvfWriter.h>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>

namespace metamer {

namespace fs = std::filesystem;

namespace {

constexpr double kMmPerInch = 25.4;

/// Nearest-neighbour map of one axis: output k ← input voxel containing output k's centre.
/// Within the tolerance the axis maps 1:1 (returns false).
bool planAxis(int32_t n, double input, double target, double tolerance,
              std::vector<int32_t>& source) {
    if (std::abs(input - target) <= tolerance * target) {
        source.resize(size_t(n));
        for (int32_t k = 0; k < n; ++k)
            source[size_t(k)] = k;
        return false;
    }
    const int64_t out = std::max<int64_t>(1, std::llround(double(n) * input / target));
    if (out > int64_t(1) << 30)
        throw UsageError("resampling to " + std::to_string(out) +
                         " voxels on one axis is too large; check the voxel size");
    source.resize(size_t(out));
    for (int64_t k = 0; k < out; ++k)
        source[size_t(k)] = int32_t(
            std::min<int64_t>(n - 1, int64_t(std::floor((double(k) + 0.5) * target / input))));
    return true;
}

std::string rgbaWords(const std::array<uint8_t, 4>& c) {
    return std::to_string(c[0]) + " " + std::to_string(c[1]) + " " + std::to_string(c[2]) + " " +
           std::to_string(c[3]);
}

std::string xmlEscape(const std::string& s) {
    std::string out;
    for (char c : s) {
        switch (c) {
        case '&':
            out += "&amp;";
            break;
        case '<':
            out += "&lt;";
            break;
        case '>':
            out += "&gt;";
            break;
        case '"':
            out += "&quot;";
            break;
        default:
            out += c;
        }
    }
    return out;
}

void writeText(const fs::path& path, const std::string& text) {
    writeFileChecked(path.string(), text.data(), text.size(), "export");
}

} // namespace

std::string gcvfLayerFileName(int32_t n) {
    return "slice_" + std::to_string(n) + ".png";
}

GcvfPlan planGcvf(const MaterialVolumeInfo& info, const GcvfOptions& o) {
    validateMaterialVolumeInfo(info, "export");
    if (o.dpiX < 1 || o.dpiX > 10000 || o.dpiY < 1 || o.dpiY > 10000)
        throw UsageError("dpi must be 1..10000, not " + std::to_string(o.dpiX) + "," +
                         std::to_string(o.dpiY));
    if (!(o.layerUm > 0 && o.layerUm <= 1000))
        throw UsageError("the layer thickness must be in (0, 1000] µm");
    if (!(o.matchTolerance >= 0 && o.matchTolerance <= 0.1))
        throw UsageError("the voxel-size tolerance must be in [0, 0.1]");
    if (o.minSlices < 0 || o.minSlices > 1000000)
        throw UsageError("the minimum slice count must be 0..1000000");
    if (o.maxMaterialsPerLayer < 1 || o.maxMaterialsPerLayer > 255)
        throw UsageError("the material limit per layer must be 1..255");
    if (o.pngCompression < 0 || o.pngCompression > 9)
        throw UsageError("the PNG compression level must be 0..9");
    for (const MaterialInfo& m : info.materials)
        if (m.rgba == o.background)
            throw UsageError("material " + m.name + " has the background colour " +
                             rgbaWords(o.background) + "; another background colour is needed");
    GcvfPlan p;
    p.inputDims = info.dims;
    p.targetVoxel = {kMmPerInch / o.dpiX, kMmPerInch / o.dpiY, o.layerUm / 1000.0};
    std::vector<int32_t> y;
    p.resampled.x =
        planAxis(info.dims.x, info.voxelSize.x, p.targetVoxel.x, o.matchTolerance, p.sourceX);
    p.resampled.y = planAxis(info.dims.y, info.voxelSize.y, p.targetVoxel.y, o.matchTolerance, y);
    p.resampled.z =
        planAxis(info.dims.z, info.voxelSize.z, p.targetVoxel.z, o.matchTolerance, p.sourceZ);
    p.sourceY.assign(y.rbegin(), y.rend()); // image row 0 = maximum y (a top view)
    p.width = int32_t(p.sourceX.size());
    p.height = int32_t(p.sourceY.size());
    p.modelLayers = int32_t(p.sourceZ.size());
    p.layers = std::max(p.modelLayers, o.minSlices);
    return p;
}

struct GcvfWriter::Impl {
    std::string path;
    MaterialVolumeInfo info;    // the slices given to writeSlice
    MaterialVolumeInfo jobInfo; // the whole job's (info itself unless options.job says more)
    GcvfOptions options;
    GcvfPlan plan;                               // the whole job's layers
    int32_t sliceBegin = 0;                      // info's first slice within the job
    int32_t layerBegin = 0, layerEnd = 0;        // the job's layers this writer writes
    std::unique_ptr<AtomicOutput> staging;       // the folder form: the job's folder
    std::unique_ptr<AtomicOutput> zipOut;        // the .gcvf form: the archive's file
    std::vector<int32_t> firstLayer, layerCount; // per input z of info (job layer indices)
    std::vector<uint32_t> table;                 // RGBA per material index, 0 = background
    std::mutex mutex;
    std::vector<uint8_t> received;
    int64_t receivedCount = 0;
    bool finished = false;
    std::vector<std::vector<uint64_t>> sliceCounts; // per input z, per material index
    std::vector<uint64_t> totals;
    // The .gcvf form writes each layer into the archive as soon as every layer before it is
    // in (so that the bytes do not depend on which thread finished first): an encoded layer
    // waits here, under its first job layer, only until then, and leaves once its last copy
    // is written.
    std::unique_ptr<detail::GcvfZip> zip;
    std::mutex zipMutex;
    std::map<int32_t, std::vector<uint8_t>> waiting;
    int32_t nextLayer = 0; // the next job layer the archive takes
    // The PNG encoder's work buffers, one set per thread, reused for every layer.
    mutable tbb::enumerable_thread_specific<detail::IndexedPngEncoder::Scratch> pngScratch;

    fs::path stagingFile(int32_t layer) const {
        return fs::path(staging->tempPath()) / gcvfLayerFileName(layer);
    }
    /// A layer in memory: the PNG bytes (the fast encoder, pngCompression 1) or the RGBA
    /// pixels (other levels, encoded by zlib through OpenImageIO when written).
    struct LayerImage {
        std::vector<uint8_t> png;
        std::vector<uint32_t> rgba;
    };
    /// Resamples, colours and encodes one input slice (nullptr: an empty layer), counting the
    /// pixels of each material index.
    LayerImage encodeLayer(const uint8_t* material, std::array<uint64_t, 256>& histogram) const;
    void writeLayerImage(int32_t layer, LayerImage&& image) {
        if (!options.zip) {
            const std::string file = stagingFile(layer).string();
            if (!image.png.empty())
                detail::writeFileBytes(file, image.png, "export " + path);
            else
                detail::writeRgbaPng(file, plan.width, plan.height,
                                     reinterpret_cast<const uint8_t*>(image.rgba.data()),
                                     options.pngCompression, "export " + path);
            return;
        }
        std::vector<uint8_t> png = !image.png.empty() ? std::move(image.png) : encodeRgba(image);
        std::lock_guard<std::mutex> lock(zipMutex);
        waiting[layer] = std::move(png);
        writeWaiting(layerEnd);
    }
    /// The zlib levels' PNG in memory (OpenImageIO through an in-memory proxy).
    std::vector<uint8_t> encodeRgba(const LayerImage& image) const;
    /// Writes the waiting layers that come next, up to job layer `end` (zipMutex held).
    void writeWaiting(int32_t end) {
        while (nextLayer < end) {
            const int32_t source = layerSourceFile(nextLayer);
            const auto it = waiting.find(source);
            if (it == waiting.end()) return;
            zip->add(gcvfLayerFileName(nextLayer), it->second.data(), it->second.size());
            ++nextLayer;
            if (nextLayer >= end || layerSourceFile(nextLayer) != source) waiting.erase(it);
        }
    }
    /// The folder form needs every layer as its own file; the archive writes each copy from
    /// the first's bytes.
    void copyLayer(int32_t from, int32_t to) const {
        if (options.zip) return;
        fs::copy_file(stagingFile(from), stagingFile(to), fs::copy_options::overwrite_existing);
    }
    int32_t layerSourceFile(int32_t layer) const {
        return layer < plan.modelLayers
                   ? firstLayer[size_t(plan.sourceZ[size_t(layer)] - sliceBegin)]
                   : plan.modelLayers;
    }
    nlohmann::ordered_json manifest() const;
};

std::vector<uint8_t> GcvfWriter::Impl::encodeRgba(const LayerImage& image) const {
    const std::string what = "export " + path;
    OIIO::ImageSpec spec(plan.width, plan.height, 4, OIIO::TypeDesc::UINT8);
    spec.attribute("oiio:UnassociatedAlpha", 1);
    spec.attribute("png:compressionLevel", options.pngCompression);
    spec.attribute("png:filter", 8); // none, as detail::writeRgbaPng (Png.cc says why)
    std::vector<unsigned char> bytes;
    OIIO::Filesystem::IOVecOutput proxy(bytes);
    auto out = OIIO::ImageOutput::create("png");
    if (!out || !out->set_ioproxy(&proxy) || !out->open("layer.png", spec) ||
        !out->write_image(OIIO::TypeDesc::UINT8, image.rgba.data()) || !out->close())
        throw Error(what +
                    ": cannot encode a layer: " + (out ? out->geterror() : OIIO::geterror()));
    return std::vector<uint8_t>(bytes.begin(), bytes.end());
}

GcvfWriter::Impl::LayerImage
GcvfWriter::Impl::encodeLayer(const uint8_t* material, std::array<uint64_t, 256>& histogram) const {
    const GcvfPlan& p = plan;
    const size_t W = size_t(info.dims.x);
    const std::vector<uint8_t> empty(material ? 0 : W, 0);
    // One image row of material indices; rows that repeat an input row (y resampling) reuse
    // the gathered row.
    std::vector<uint8_t> gathered(p.resampled.x ? size_t(p.width) : 0);
    int32_t gatheredY = -1;
    auto rowOf = [&](int32_t r) -> const uint8_t* {
        const int32_t y = p.sourceY[size_t(r)];
        const uint8_t* row = material ? material + size_t(y) * W : empty.data();
        if (!p.resampled.x) return row;
        if (y != gatheredY || !material) {
            for (int32_t c = 0; c < p.width; ++c)
                gathered[size_t(c)] = row[p.sourceX[size_t(c)]];
            gatheredY = y;
        }
        return gathered.data();
    };
    LayerImage image;
    if (options.pngCompression == 1) {
        detail::IndexedPngEncoder encoder(p.width, p.height, table, &pngScratch.local());
        for (int32_t r = 0; r < p.height; ++r)
            encoder.addRow(rowOf(r));
        histogram = encoder.counts();
        image.png = encoder.finish();
        return image;
    }
    image.rgba.resize(size_t(p.width) * size_t(p.height));
    for (int32_t r = 0; r < p.height; ++r) {
        const uint8_t* row = rowOf(r);
        uint32_t* out = image.rgba.data() + size_t(r) * size_t(p.width);
        for (int32_t c = 0; c < p.width; ++c) {
            ++histogram[row[c]];
            out[c] = table[row[c]];
        }
    }
    return image;
}

GcvfWriter::GcvfWriter(const std::string& path, const MaterialVolumeInfo& info,
                       const GcvfOptions& options)
    : mImpl(std::make_unique<Impl>()) {
    Impl& s = *mImpl;
    s.path = fs::path(path).has_filename() ? path : fs::path(path).parent_path().string();
    s.info = info;
    s.options = options;
    s.jobInfo = info;
    if (options.job.inputSlices > 0) {
        if (options.job.sliceBegin < 0 ||
            int64_t(options.job.sliceBegin) + info.dims.z > options.job.inputSlices)
            throw Error("export " + s.path + ": slices " + std::to_string(options.job.sliceBegin) +
                        ".." + std::to_string(int64_t(options.job.sliceBegin) + info.dims.z - 1) +
                        " do not lie in the job's " + std::to_string(options.job.inputSlices));
        s.jobInfo.dims.z = options.job.inputSlices;
        s.jobInfo.originMm = options.job.originMm;
        s.sliceBegin = options.job.sliceBegin;
    }
    s.plan = planGcvf(s.jobInfo, options);
    if (fs::is_directory(s.path) && options.zip)
        throw InputError(s.path + " is a folder; a .gcvf output must be a file");
    if (fs::exists(s.path) && !fs::is_directory(s.path) && !options.zip)
        throw InputError(s.path + " exists and is not a folder");
    s.table = detail::materialRgbaTable(info);
    s.table[0] = detail::packRgba(options.background.data());
    const int32_t D = info.dims.z;
    // The job's layers whose input slices are ours (sourceZ ascends); the part that ends the
    // job also writes the padding layers on top.
    const int32_t z0 = s.sliceBegin, z1 = s.sliceBegin + D;
    const auto& source = s.plan.sourceZ;
    s.layerBegin = int32_t(std::lower_bound(source.begin(), source.end(), z0) - source.begin());
    s.layerEnd = z1 == s.jobInfo.dims.z
                     ? s.plan.layers
                     : int32_t(std::lower_bound(source.begin(), source.end(), z1) - source.begin());
    s.firstLayer.assign(size_t(D), -1);
    s.layerCount.assign(size_t(D), 0);
    for (int32_t k = s.layerBegin; k < std::min(s.layerEnd, s.plan.modelLayers); ++k) {
        const int32_t z = source[size_t(k)] - z0;
        if (s.firstLayer[size_t(z)] < 0) s.firstLayer[size_t(z)] = k;
        ++s.layerCount[size_t(z)];
    }
    s.received.assign(size_t(D), 0);
    s.sliceCounts.assign(size_t(D), {});
    s.nextLayer = s.layerBegin;
    if (options.zip) {
        s.zipOut = std::make_unique<AtomicOutput>(s.path);
        s.zip = std::make_unique<detail::GcvfZip>(s.zipOut->tempPath(), "export " + s.path);
    } else {
        s.staging = std::make_unique<AtomicOutput>(s.path, /*directory=*/true);
    }
}

GcvfWriter::~GcvfWriter() = default;

const GcvfPlan& GcvfWriter::plan() const {
    return mImpl->plan;
}
const std::vector<uint64_t>& GcvfWriter::voxelCounts() const {
    return mImpl->totals;
}

void GcvfWriter::writeSlice(int32_t z, const uint8_t* material) {
    Impl& s = *mImpl;
    const std::string what = "export " + s.path + ": input slice " + std::to_string(z);
    if (z < 0 || z >= s.info.dims.z)
        throw Error(what + " is outside 0.." + std::to_string(s.info.dims.z - 1));
    {
        std::lock_guard<std::mutex> lock(s.mutex);
        if (s.finished) throw Error(what + ": the writer is finished");
        if (s.received[size_t(z)]) throw Error(what + " was given twice");
        s.received[size_t(z)] = 1;
    }
    const size_t nMaterials = s.info.materials.size() + 1;
    std::vector<uint64_t> counts(nMaterials, 0);
    if (s.layerCount[size_t(z)] > 0) {
        std::array<uint64_t, 256> histogram{};
        Impl::LayerImage image = s.encodeLayer(material, histogram);
        for (size_t m = nMaterials; m < 256; ++m)
            if (histogram[m])
                throw Error(what + ": material index " + std::to_string(m) +
                            " is not in the table (" + std::to_string(nMaterials - 1) +
                            " materials)");
        std::string used;
        int usedCount = 0;
        for (size_t m = 1; m < nMaterials; ++m)
            if (histogram[m]) {
                used += (usedCount++ ? ", " : "") + s.info.materials[m - 1].name;
            }
        if (usedCount > s.options.maxMaterialsPerLayer)
            throw InputError(what + " (layer " + std::to_string(s.firstLayer[size_t(z)]) +
                             ") uses " + std::to_string(usedCount) + " materials (" + used +
                             "); GrabCAD Voxel Print takes at most " +
                             std::to_string(s.options.maxMaterialsPerLayer) + " colours per layer");
        std::copy(histogram.begin(), histogram.begin() + long(nMaterials), counts.begin());
        const int32_t first = s.firstLayer[size_t(z)];
        s.writeLayerImage(first, std::move(image));
        for (int32_t k = 1; k < s.layerCount[size_t(z)]; ++k)
            s.copyLayer(first, first + k);
    }
    std::lock_guard<std::mutex> lock(s.mutex);
    s.sliceCounts[size_t(z)] = std::move(counts);
    ++s.receivedCount;
}

void GcvfWriter::finish() {
    Impl& s = *mImpl;
    {
        std::lock_guard<std::mutex> lock(s.mutex);
        if (s.finished) return;
        if (s.receivedCount != int64_t(s.received.size())) {
            const auto missing = std::find(s.received.begin(), s.received.end(), 0);
            throw Error("export " + s.path + ": input slice " +
                        std::to_string(missing - s.received.begin()) + " was never written");
        }
        s.finished = true;
    }
    const GcvfPlan& p = s.plan;
    const size_t nMaterials = s.info.materials.size() + 1;
    s.totals.assign(nMaterials, 0);
    for (size_t z = 0; z < s.sliceCounts.size(); ++z)
        for (size_t m = 0; m < s.sliceCounts[z].size(); ++m)
            s.totals[m] += s.sliceCounts[z][m] * uint64_t(s.layerCount[z]);
    if (s.layerEnd > p.modelLayers) {
        // Padding on top: empty layers after the model leave the print as it is, while GrabCAD
        // refuses jobs of fewer than 30 slices.
        std::array<uint64_t, 256> histogram{};
        s.writeLayerImage(p.modelLayers, s.encodeLayer(nullptr, histogram));
        for (int32_t k = p.modelLayers + 1; k < p.layers; ++k)
            s.copyLayer(p.modelLayers, k);
        s.totals[0] += uint64_t(p.layers - p.modelLayers) * uint64_t(p.width) * uint64_t(p.height);
    }
    const nlohmann::ordered_json manifest = s.manifest();
    const std::string config = detail::gcvfConfigXml(
        manifest, s.layerBegin, s.layerEnd - s.layerBegin, s.options.maxMaterialsPerLayer);
    if (s.options.zip) {
        // Every layer is in the archive now; ConfigFile.xml and manifest.json, which carry
        // the totals, come last.
        std::lock_guard<std::mutex> lock(s.zipMutex);
        s.writeWaiting(s.layerEnd);
        if (s.nextLayer != s.layerEnd)
            throw Error("export " + s.path + ": layer " + std::to_string(s.nextLayer) +
                        " was never encoded");
        const std::string manifestText = manifest.dump(2) + "\n";
        s.zip->add("ConfigFile.xml", config.data(), config.size());
        s.zip->add("manifest.json", manifestText.data(), manifestText.size());
        s.zip->close();
        s.zip.reset();
        s.zipOut->commit();
    } else {
        writeText(fs::path(s.staging->tempPath()) / "ConfigFile.xml", config);
        writeText(fs::path(s.staging->tempPath()) / "manifest.json", manifest.dump(2) + "\n");
        s.staging->commit();
    }
}

namespace detail {

std::string gcvfConfigXml(const nlohmann::ordered_json& m, int32_t start, int32_t count,
                          int maxColors) {
    auto rgba = [](const nlohmann::ordered_json& c) {
        return std::to_string(c[0].get<int>()) + " " + std::to_string(c[1].get<int>()) + " " +
               std::to_string(c[2].get<int>()) + " " + std::to_string(c[3].get<int>());
    };
    std::ostringstream x;
    x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<!-- GCVF - GrabCAD Voxel Print File, written by metamer "
      << m.at("version").get<std::string>() << " -->\n"
      << "<GCVF>\n"
      << "    <Version>2</Version>\n"
      << "    <Resolution>\n"
      << "        <XDpi>" << m.at("dpi")[0].get<int>() << "</XDpi>\n"
      << "        <YDpi>" << m.at("dpi")[1].get<int>() << "</YDpi>\n"
      << "        <SliceThicknessNanoMeter>" << m.at("layer_thickness_nm").get<long long>()
      << "</SliceThicknessNanoMeter>\n"
      << "    </Resolution>\n"
      << "    <SliceDimensions>\n"
      << "        <SliceWidth>" << m.at("size")[0].get<int32_t>() << "</SliceWidth>\n"
      << "        <SliceHeight>" << m.at("size")[1].get<int32_t>() << "</SliceHeight>\n"
      << "    </SliceDimensions>\n"
      << "    <SliceRange>\n"
      << "        <StartIndex>" << start << "</StartIndex>\n"
      << "        <NumberOfSlices>" << count << "</NumberOfSlices>\n"
      << "    </SliceRange>\n"
      << "    <BitDepth>4</BitDepth>\n" // bytes per pixel: 32-bit RGBA
      << "    <MaxNumberOfColors>" << maxColors << "</MaxNumberOfColors>\n"
      << "    <DataSemantics>Materials</DataSemantics>\n"
      << "    <CreationMode>MODEL_ONLY</CreationMode>\n"
      << "    <ImageFilePrefix>slice_</ImageFilePrefix>\n"
      << "    <MaterialList>\n"
      << "        <BackGroundMaterialRGBA>" << rgba(m.at("background_rgba"))
      << "</BackGroundMaterialRGBA>\n";
    for (const auto& material : m.at("materials")) {
        const uint64_t voxels = material.at("voxel_count").get<uint64_t>();
        if (!voxels) continue; // list what the printer must load
        x << "        <Material>\n"
          << "            <Name>" << xmlEscape(material.at("name").get<std::string>())
          << "</Name>\n"
          << "            <RGBA>" << rgba(material.at("rgba")) << "</RGBA>\n"
          << "            <VoxelCount>" << voxels << "</VoxelCount>\n"
          << "        </Material>\n";
    }
    x << "    </MaterialList>\n"
      << "</GCVF>\n";
    return x.str();
}

} // namespace detail

nlohmann::ordered_json GcvfWriter::Impl::manifest() const {
    nlohmann::ordered_json m;
    m["format"] = "metamer grabcad voxel print";
    m["version"] = kVersion;
    m["command_line"] = options.commandLine;
    m["size"] = {plan.width, plan.height, plan.layers};
    m["dpi"] = {options.dpiX, options.dpiY};
    m["layer_thickness_nm"] = std::llround(options.layerUm * 1000.0);
    m["voxel_size_mm"] = {plan.targetVoxel.x, plan.targetVoxel.y, plan.targetVoxel.z};
    m["origin_mm"] = {jobInfo.originMm.x, jobInfo.originMm.y, jobInfo.originMm.z};
    m["model_slices"] = plan.modelLayers;
    m["padding_slices"] = plan.layers - plan.modelLayers;
    m["slice_count"] = plan.layers;
    m["first_slice"] = 0;
    m["slice_file_pattern"] = "slice_%d.png";
    m["orientation"] = {{"slice_0", "first printed layer (build plate side), input z = 0"},
                        {"columns", "+x, column 0 = minimum x"},
                        {"rows", "row 0 = maximum y (image = top view, +y up)"}};
    m["input"] = {
        {"size", {jobInfo.dims.x, jobInfo.dims.y, jobInfo.dims.z}},
        {"voxel_size_mm", {jobInfo.voxelSize.x, jobInfo.voxelSize.y, jobInfo.voxelSize.z}},
        {"resampled", {bool(plan.resampled.x), bool(plan.resampled.y), bool(plan.resampled.z)}},
        {"metadata", jobInfo.metadata.is_null() ? nlohmann::json::object() : jobInfo.metadata}};
    m["background_rgba"] = {options.background[0], options.background[1], options.background[2],
                            options.background[3]};
    m["background_voxels"] = totals[0];
    nlohmann::ordered_json mats = nlohmann::ordered_json::array();
    for (size_t i = 0; i < jobInfo.materials.size(); ++i) {
        const auto& c = jobInfo.materials[i].rgba;
        mats.push_back({{"index", i + 1},
                        {"name", jobInfo.materials[i].name},
                        {"rgba", {c[0], c[1], c[2], c[3]}},
                        {"voxel_count", totals[i + 1]}});
    }
    m["materials"] = mats;
    if (!options.job.identity.empty()) {
        // Which part of which job this is (docs/shards.md); GrabCAD reads ConfigFile.xml only.
        m["job"] = {{"identity", options.job.identity},
                    {"input_slices", jobInfo.dims.z},
                    {"slices", {sliceBegin, sliceBegin + info.dims.z}},
                    {"layers", {layerBegin, layerEnd}},
                    {"max_colors_per_layer", options.maxMaterialsPerLayer}};
    }
    return m;
}

namespace detail {} // namespace detail

void exportGcvf(const MaterialSliceReader& input, const std::string& output,
                const GcvfOptions& options) {
    const MaterialVolumeInfo& info = input.info();
    if (input.zBegin() != 0 || input.zEnd() != info.dims.z)
        throw InputError("the input holds slices " + std::to_string(input.zBegin()) + ".." +
                         std::to_string(input.zEnd() - 1) + " of 0.." +
                         std::to_string(info.dims.z - 1) + "; a printer job needs them all");
    GcvfWriter writer(output, info, options);
    const size_t n = size_t(info.dims.x) * size_t(info.dims.y);
    tbb::enumerable_thread_specific<std::vector<uint8_t>> buffers(
        [n] { return std::vector<uint8_t>(n); });
    Progress progress("export", uint64_t(info.dims.z));
    tbb::parallel_for(tbb::blocked_range<int32_t>(0, info.dims.z, 1),
                      [&](const tbb::blocked_range<int32_t>& r) {
                          std::vector<uint8_t>& buffer = buffers.local();
                          for (int32_t z = r.begin(); z != r.end(); ++z) {
                              input.readSlice(z, buffer.data());
                              writer.writeSlice(z, buffer.data());
                              progress.advance();
                          }
                      });
    progress.finish();
    writer.finish();
}

} // namespace metamer
