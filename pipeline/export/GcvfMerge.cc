// Merging job parts: read each part's manifest "job" record, check that they are one job
// and cover its slices exactly once, then write the job as GcvfWriter would: the layer entries
// copied in order, ConfigFile.xml and manifest.json from the summed voxel counts.
#include "GcvfZip.h"

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/export/GcvfMerge.h>
#include <metamer/export/GcvfWriter.h>
#include <zip.h>

#include <zip.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

namespace metamer {

namespace fs = std::filesystem;

namespace {

using Json = nlohmann::ordered_json;

/// One part, open for reading until the merged job is written.
struct Part {
    std::string path;
    zip_t* zip = nullptr; // a .gcvf; else a folder
    Json manifest;
    std::string identity;
    int32_t inputSlices = 0, sliceBegin = 0, sliceEnd = 0, layerBegin = 0, layerEnd = 0;

    Part() = default;
    Part(const Part&) = delete;
    Part& operator=(const Part&) = delete;
    ~Part() {
        if (zip) zip_discard(zip); // opened read-only: nothing is written
    }

    std::string range() const {
        return "slices " + std::to_string(sliceBegin) + ".." + std::to_string(sliceEnd - 1);
    }
    std::string named() const { return path + " (" + range() + ")"; }

    bool has(const std::string& name) const {
        return zip ? zip_name_locate(zip, name.c_str(), 0) >= 0
                   : fs::is_regular_file(fs::path(path) / name);
    }
    std::string read(const std::string& name) const {
        if (!zip) {
            std::ifstream in(fs::path(path) / name, std::ios::binary);
            std::ostringstream ss;
            ss << in.rdbuf();
            if (!in) throw InputError(path + ": cannot read " + name);
            return ss.str();
        }
        const zip_int64_t index = zip_name_locate(zip, name.c_str(), 0);
        zip_stat_t st;
        zip_file_t* f = nullptr;
        if (index < 0 || zip_stat_index(zip, zip_uint64_t(index), 0, &st) != 0 ||
            !(f = zip_fopen_index(zip, zip_uint64_t(index), 0)))
            throw InputError(path + ": cannot read " + name + ": " + zip_strerror(zip));
        std::string bytes(size_t(st.size), '\0');
        const zip_int64_t got = zip_fread(f, bytes.data(), st.size);
        // libzip checks the entry's CRC when a read reaches its end.
        char end;
        const zip_int64_t after = got == zip_int64_t(st.size) ? zip_fread(f, &end, 1) : -1;
        zip_fclose(f);
        if (got != zip_int64_t(st.size) || after != 0)
            throw InputError(path + ": " + name +
                             " is damaged (its bytes do not match its CRC; a truncated or "
                             "corrupted part?)");
        return bytes;
    }
};

std::unique_ptr<Part> openPart(const std::string& path) {
    auto part = std::make_unique<Part>();
    part->path = path;
    if (fs::is_directory(path)) {
        if (!part->has("manifest.json"))
            throw InputError(path + " is not a metamer job folder (no manifest.json)");
    } else if (fs::is_regular_file(path)) {
        int error = 0;
        part->zip = zip_open(path.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &error);
        if (!part->zip) {
            zip_error_t e;
            zip_error_init_with_code(&e, error);
            const std::string msg = zip_error_strerror(&e);
            zip_error_fini(&e);
            throw InputError(path + " is not a readable .gcvf job (" + msg +
                             "); a truncated or partial file?");
        }
        if (!part->has("manifest.json"))
            throw InputError(path + " is not a metamer job (no manifest.json)");
    } else {
        throw InputError(path + " does not exist");
    }
    try {
        part->manifest = Json::parse(part->read("manifest.json"));
    } catch (const nlohmann::json::exception& e) {
        throw InputError(path + ": manifest.json is not valid JSON (" + std::string(e.what()) +
                         ")");
    }
    const Json& m = part->manifest;
    if (!m.is_object() || m.value("format", "") != "metamer grabcad voxel print")
        throw InputError(path + " is not a metamer GrabCAD job");
    if (!m.contains("job"))
        throw InputError(path + " has no part record (manifest.json \"job\"); only "
                                "jobs written by metamer print can be merged");
    try {
        const Json& j = m.at("job");
        part->identity = j.at("identity").get<std::string>();
        part->inputSlices = j.at("input_slices").get<int32_t>();
        part->sliceBegin = j.at("slices").at(0).get<int32_t>();
        part->sliceEnd = j.at("slices").at(1).get<int32_t>();
        part->layerBegin = j.at("layers").at(0).get<int32_t>();
        part->layerEnd = j.at("layers").at(1).get<int32_t>();
        j.at("max_colors_per_layer").get<int>();
        m.at("background_voxels").get<uint64_t>();
        for (const Json& material : m.at("materials"))
            material.at("voxel_count").get<uint64_t>();
        m.at("slice_count").get<int32_t>();
    } catch (const nlohmann::json::exception& e) {
        throw InputError(path + ": its manifest.json part record is malformed (" +
                         std::string(e.what()) + ")");
    }
    if (part->sliceBegin < 0 || part->sliceEnd <= part->sliceBegin ||
        part->sliceEnd > part->inputSlices || part->layerBegin < 0 ||
        part->layerEnd < part->layerBegin)
        throw InputError(path + ": its part record gives impossible ranges");
    if (!part->has("ConfigFile.xml"))
        throw InputError(path + " has no ConfigFile.xml (a truncated part?)");
    for (int32_t k = part->layerBegin; k < part->layerEnd; ++k)
        if (!part->has(gcvfLayerFileName(k)))
            throw InputError(path + ": layer " + gcvfLayerFileName(k) +
                             " is missing (a truncated part?)");
    // Every entry read once against its CRC, so that a damaged part is named now rather than
    // failing the archive being written.
    if (part->zip)
        for (int32_t k = part->layerBegin; k < part->layerEnd; ++k)
            part->read(gcvfLayerFileName(k));
    return part;
}

/// What must be equal in every part of one job: the manifest without the part's own counts
/// and ranges (and the recorded command line, which may list options in another order).
Json jobHeader(const Json& m) {
    Json h = m;
    h.erase("background_voxels");
    h.erase("command_line");
    for (Json& material : h["materials"])
        material.erase("voxel_count");
    h["job"].erase("slices");
    h["job"].erase("layers");
    return h;
}

std::string shortened(const Json& v) {
    std::string s = v.dump();
    return s.size() > 80 ? s.substr(0, 77) + "..." : s;
}

void checkSameJob(const Part& a, const Part& b) {
    const Json ha = jobHeader(a.manifest), hb = jobHeader(b.manifest);
    if (ha == hb) return;
    // The printer geometry first: it says the most about what went wrong.
    for (const char* key :
         {"/size", "/dpi", "/layer_thickness_nm", "/voxel_size_mm", "/origin_mm",
          "/background_rgba", "/materials", "/input/size", "/input/voxel_size_mm"}) {
        const Json::json_pointer at(key);
        const Json va = ha.contains(at) ? ha.at(at) : Json();
        const Json vb = hb.contains(at) ? hb.at(at) : Json();
        if (va != vb)
            throw InputError(a.path + " and " + b.path +
                             " are parts of different jobs: their printer geometry differs (" +
                             std::string(key + 1) + " " + shortened(va) + " against " +
                             shortened(vb) + ")");
    }
    if (a.identity != b.identity)
        throw InputError(a.path + " and " + b.path +
                         " come from different inputs or settings (job identity " +
                         a.identity.substr(0, 16) + "… against " + b.identity.substr(0, 16) +
                         "…); rerun the odd part with the job's inputs and options");
    for (const auto& [key, value] : ha.items())
        if (hb.value(key, Json()) != value)
            throw InputError(a.path + " and " + b.path +
                             " are parts of different jobs (their manifests' " + key + " differ)");
    throw InputError(a.path + " and " + b.path + " are parts of different jobs");
}

void writeText(const fs::path& path, const std::string& text) {
    writeFileChecked(path.string(), text.data(), text.size(), "merge");
}

} // namespace

GcvfMergeResult mergeGcvf(const std::vector<std::string>& paths, const std::string& output,
                          bool zip) {
    if (paths.empty()) throw UsageError("no parts given");
    std::vector<std::unique_ptr<Part>> parts;
    for (const std::string& p : paths)
        parts.push_back(openPart(p));
    std::stable_sort(parts.begin(), parts.end(),
                     [](const auto& a, const auto& b) { return a->sliceBegin < b->sliceBegin; });
    const Part& first = *parts.front();
    for (const auto& p : parts)
        checkSameJob(first, *p);
    const int32_t slices = first.inputSlices;
    if (first.sliceBegin != 0)
        throw InputError("slices 0.." + std::to_string(first.sliceBegin - 1) + " of the job's " +
                         std::to_string(slices) + " are missing: the first part given, " +
                         first.named() + ", does not start the job");
    for (size_t i = 1; i < parts.size(); ++i) {
        const Part& a = *parts[i - 1];
        const Part& b = *parts[i];
        if (b.sliceBegin < a.sliceEnd)
            throw InputError(a.named() + " and " + b.named() + " overlap; give each slice once");
        if (b.sliceBegin > a.sliceEnd)
            throw InputError("slices " + std::to_string(a.sliceEnd) + ".." +
                             std::to_string(b.sliceBegin - 1) + " are missing between " +
                             a.named() + " and " + b.named());
        if (b.layerBegin != a.layerEnd)
            throw InputError(a.named() + " ends at layer " + std::to_string(a.layerEnd) + " but " +
                             b.named() + " starts at layer " + std::to_string(b.layerBegin) +
                             "; the parts are inconsistent");
    }
    const Part& last = *parts.back();
    const int32_t layers = first.manifest.at("slice_count").get<int32_t>();
    if (last.sliceEnd != slices)
        throw InputError("slices " + std::to_string(last.sliceEnd) + ".." +
                         std::to_string(slices - 1) + " of the job's " + std::to_string(slices) +
                         " are missing: the last part given, " + last.named() +
                         ", does not end the job");
    if (first.layerBegin != 0 || last.layerEnd != layers)
        throw InputError("the parts hold layers " + std::to_string(first.layerBegin) + ".." +
                         std::to_string(last.layerEnd - 1) + " of the job's " +
                         std::to_string(layers) + "; the parts are inconsistent");

    // The job's manifest: the first part's, with the summed counts and the whole range.
    Json m = first.manifest;
    uint64_t background = 0;
    std::vector<uint64_t> counts(m.at("materials").size(), 0);
    for (const auto& p : parts) {
        background += p->manifest.at("background_voxels").get<uint64_t>();
        for (size_t i = 0; i < counts.size(); ++i)
            counts[i] += p->manifest.at("materials").at(i).at("voxel_count").get<uint64_t>();
    }
    m["background_voxels"] = background;
    for (size_t i = 0; i < counts.size(); ++i)
        m["materials"][i]["voxel_count"] = counts[i];
    m["job"]["slices"] = {0, slices};
    m["job"]["layers"] = {0, layers};
    const std::string manifest = m.dump(2) + "\n";
    const std::string config =
        detail::gcvfConfigXml(m, 0, layers, m.at("job").at("max_colors_per_layer").get<int>());

    if (zip) {
        if (fs::is_directory(output))
            throw InputError(output + " is a folder; a .gcvf output must be a file");
        AtomicOutput out(output);
        // The same archive as a single run writes (GcvfWriter): the layers in order, then
        // ConfigFile.xml and manifest.json.
        detail::GcvfZip archive(out.tempPath(), "merge " + output);
        for (const auto& p : parts)
            for (int32_t k = p->layerBegin; k < p->layerEnd; ++k) {
                const std::string name = gcvfLayerFileName(k);
                const std::string bytes = p->read(name);
                archive.add(name, bytes.data(), bytes.size());
            }
        archive.add("ConfigFile.xml", config.data(), config.size());
        archive.add("manifest.json", manifest.data(), manifest.size());
        archive.close();
        out.commit();
    } else {
        const std::string dir =
            fs::path(output).has_filename() ? output : fs::path(output).parent_path().string();
        if (fs::exists(dir) && !fs::is_directory(dir))
            throw InputError(dir + " exists and is not a folder");
        AtomicOutput out(dir, /*directory=*/true);
        const fs::path tmp(out.tempPath());
        for (const auto& p : parts)
            for (int32_t k = p->layerBegin; k < p->layerEnd; ++k) {
                const std::string name = gcvfLayerFileName(k);
                if (p->zip)
                    writeText(tmp / name, p->read(name));
                else
                    fs::copy_file(fs::path(p->path) / name, tmp / name);
            }
        writeText(tmp / "ConfigFile.xml", config);
        writeText(tmp / "manifest.json", manifest);
        out.commit();
    }
    GcvfMergeResult result;
    result.parts = int32_t(parts.size());
    result.layers = layers;
    result.inputSlices = slices;
    result.identity = first.identity;
    return result;
}

} // namespace metamer
