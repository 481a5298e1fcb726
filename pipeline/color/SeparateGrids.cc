// Separation of whole files. Voxels are gathered in the grids' leaf order (deterministic), so
// one array call per file maps every voxel once; the tone grids get the colour grid's
// topology and transform.
#include <metamer/color/SeparateGrids.h>

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/io/SliceStackWriter.h>
#include <metamer/io/VdbFile.h>

#include <OpenImageIO/imageio.h>
#include <nlohmann/json.hpp>
#include <openvdb/io/File.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace metamer {

namespace {

namespace fs = std::filesystem;

/// Fills tone (five grids; null = make new ones with color's transform) over the active voxels
/// of color: α from alpha (1 where alpha is null). Voxels whose tone is already active and ≥ 0
/// (raw tones from voxelize, scene key "cmykg") keep it; those < 0 (kNoTone) or inactive are
/// separated, all in one array call in the grid's leaf order — exactly what `metamer print`
/// does on its payload table, so the two give the same floats. Returns the voxels mapped.
size_t fillTones(const openvdb::Vec3SGrid& color, const openvdb::FloatGrid* alpha,
                 std::array<openvdb::FloatGrid::Ptr, 5>& tone, const Separator& separator) {
    const bool existing = tone[0] != nullptr;
    if (!existing) {
        for (size_t c = 0; c < 5; ++c) {
            tone[c] = openvdb::FloatGrid::create(0.0f);
            tone[c]->setName(kToneGridNames[c]);
            tone[c]->setTransform(color.transform().copy());
            tone[c]->setGridClass(openvdb::GRID_UNKNOWN);
        }
    }
    std::vector<openvdb::Coord> coords;
    std::vector<glm::vec4> rgba;
    const openvdb::FloatGrid::Ptr opaque = openvdb::FloatGrid::create(1.0f);
    auto alphaAcc = (alpha ? *alpha : *opaque).getConstAccessor();
    auto toneAcc = tone[0]->getConstAccessor();
    for (auto it = color.cbeginValueOn(); it; ++it) {
        if (!it.isVoxelValue())
            throw InputError("separate: the color grid has active tiles; expected voxels only");
        float t = 0.0f;
        if (existing && toneAcc.probeValue(it.getCoord(), t) && !(t < 0.0f))
            continue; // raw tones stay
        const openvdb::Vec3s c = *it;
        coords.push_back(it.getCoord());
        rgba.emplace_back(c.x(), c.y(), c.z(), alphaAcc.getValue(it.getCoord()));
    }
    std::vector<ToneValues> values(rgba.size());
    separator.rgbaToTone(rgba.data(), rgba.size(), values.data());
    for (size_t c = 0; c < 5; ++c) {
        auto acc = tone[c]->getAccessor();
        for (size_t i = 0; i < coords.size(); ++i)
            acc.setValueOn(coords[i], values[i][c]);
    }
    return coords.size();
}

} // namespace

size_t separateSurface(SurfaceVolume& volume, const Separator& separator) {
    if (!volume.color) throw InputError("separate: the surface has no color grid");
    const bool fresh = !volume.hasTone();
    const size_t mapped = fillTones(*volume.color, volume.alpha.get(), volume.tone, separator);
    if (fresh)
        for (auto& g : volume.tone)
            g->setTransform(volume.transform);
    return mapped;
}

size_t separateVolumeFile(const std::string& input, const std::string& output,
                          const Separator& separator, const std::string& commandLine) {
    openvdb::initialize();
    openvdb::GridPtrVecPtr grids;
    openvdb::MetaMap::Ptr meta;
    // OpenVDB trusts the sizes a file declares; the scan refuses a damaged file before the
    // (delayed) load below allocates by them.
    checkVdbFile(input, /*forDelayedLoading=*/true);
    try {
        openvdb::io::File file(inputPath(input));
        file.open(/*delayLoad=*/true);
        grids = file.getGrids();
        meta = file.getMetadata();
        file.close();
    } catch (const openvdb::Exception& e) {
        throw InputError("separate: " + input + ": " + e.what());
    }
    openvdb::Vec3SGrid::Ptr color;
    openvdb::FloatGrid::Ptr alpha;
    openvdb::GridPtrVec out;
    std::array<openvdb::FloatGrid::Ptr, 5> tone;
    for (const auto& g : *grids) {
        bool isTone = false;
        for (size_t c = 0; c < 5; ++c) {
            if (g->getName() != kToneGridNames[c]) continue;
            isTone = true;
            tone[c] = openvdb::gridPtrCast<openvdb::FloatGrid>(g);
            if (!tone[c])
                throw InputError("separate: " + input + ": grid " + kToneGridNames[c] +
                                 " is not a Float grid");
        }
        if (isTone) continue; // written after the others, filled
        if (g->getName() == "color") color = openvdb::gridPtrCast<openvdb::Vec3SGrid>(g);
        if (g->getName() == "alpha") alpha = openvdb::gridPtrCast<openvdb::FloatGrid>(g);
        out.push_back(g);
    }
    if (!color) throw InputError("separate: " + input + ": no Vec3s grid named 'color'");
    const int present =
        int(std::count_if(tone.begin(), tone.end(), [](auto& g) { return bool(g); }));
    if (present != 0 && present != 5)
        throw InputError("separate: " + input + ": has " + std::to_string(present) +
                         " of the five tone grids (tone_c … tone_gamma); expected all or none");
    const size_t mapped = fillTones(*color, alpha.get(), tone, separator);
    for (auto& g : tone) {
        if (present == 0) g->setTransform(color->transformPtr());
        out.push_back(g);
    }
    meta->removeMeta("metamer:command_line");
    meta->insertMeta("metamer:command_line", openvdb::StringMetadata(commandLine));
    AtomicOutput atomic(output);
    // Checks every write, the flush, the close and the size (a full disk is an InputError).
    writeVdbFile(output, atomic.tempPath(), out, *meta);
    atomic.commit();
    return mapped;
}

size_t separateSliceStack(const std::string& input, const std::string& output,
                          const Separator& separator, const std::string& producer) {
    const fs::path folder(input);
    std::ifstream mf(folder / "manifest.json");
    if (!mf) throw InputError("separate: " + input + ": no manifest.json (not a slice stack)");
    nlohmann::json m;
    try {
        mf >> m;
    } catch (const nlohmann::json::exception& e) {
        throw InputError("separate: " + input + "/manifest.json: " + e.what());
    }
    std::vector<SliceChannel> channels;
    int r = -1, g = -1, b = -1, a = -1, object = -1;
    std::array<int, 5> toneIndex{-1, -1, -1, -1, -1};
    try {
        for (const auto& c : m.at("channels")) {
            const std::string name = c.at("name");
            const int index = int(channels.size());
            for (size_t t = 0; t < 5; ++t)
                if (name == kToneGridNames[t]) toneIndex[t] = index;
            if (name == "R") r = index;
            if (name == "G") g = index;
            if (name == "B") b = index;
            if (name == "A") a = index;
            if (name == "object") object = index;
            channels.push_back({name, c.at("type") == "uint32"});
        }
    } catch (const nlohmann::json::exception& e) {
        throw InputError("separate: " + input + "/manifest.json: " + e.what());
    }
    if (r < 0 || g < 0 || b < 0)
        throw InputError("separate: " + input + ": the stack has no R, G, B channels");
    const size_t inputChannels = channels.size();
    // A stack from `metamer distance` may carry tone channels (raw "cmykg" tones, kNoTone
    // elsewhere): they are filled in place; otherwise five are appended.
    const int tonesPresent =
        int(std::count_if(toneIndex.begin(), toneIndex.end(), [](int i) { return i >= 0; }));
    if (tonesPresent != 0 && tonesPresent != 5)
        throw InputError("separate: " + input + ": has " + std::to_string(tonesPresent) +
                         " of the five tone channels; expected all or none");
    if (tonesPresent == 0)
        for (size_t t = 0; t < 5; ++t) {
            toneIndex[t] = int(channels.size());
            channels.push_back({kToneGridNames[t], false});
        }
    const auto size = m.at("size").get<std::vector<int>>();
    const auto voxel = m.at("voxel_size_mm").get<std::vector<double>>();
    const auto origin = m.at("origin_mm").get<std::vector<double>>();
    const int first = m.at("first_slice").get<int>(), last = m.at("last_slice").get<int>();
    const glm::ivec3 dims(size.at(0), size.at(1), size.at(2));
    SliceStackWriter writer(output, dims, {voxel.at(0), voxel.at(1), voxel.at(2)},
                            {origin.at(0), origin.at(1), origin.at(2)}, channels, producer);
    const size_t n = size_t(dims.x) * size_t(dims.y);
    size_t mapped = 0;
    std::vector<std::vector<uint32_t>> data(channels.size(), std::vector<uint32_t>(n));
    std::vector<glm::vec4> rgba;
    std::vector<ToneValues> tone;
    for (int z = first; z <= last; ++z) {
        const std::string path = (folder / sliceFileName(z)).string();
        auto in = OIIO::ImageInput::open(path);
        if (!in) throw InputError("separate: " + path + ": " + OIIO::geterror());
        const OIIO::ImageSpec& spec = in->spec();
        if (spec.width != dims.x || spec.height != dims.y ||
            size_t(spec.nchannels) != inputChannels)
            throw InputError("separate: " + path + ": size or channels differ from the manifest");
        for (size_t c = 0; c < inputChannels; ++c) {
            // EXR stores channels sorted by name, not in the manifest's order: read by name.
            const int at = spec.channelindex(channels[c].name);
            if (at < 0)
                throw InputError("separate: " + path + ": it lacks the channel '" +
                                 channels[c].name + "' the manifest lists");
            const auto type = channels[c].integer ? OIIO::TypeDesc::UINT32 : OIIO::TypeDesc::FLOAT;
            if (!in->read_image(0, 0, at, at + 1, type, data[c].data()))
                throw InputError("separate: " + path + ": " + in->geterror());
        }
        in->close();
        auto f = [&](int c, size_t p) {
            float v;
            std::memcpy(&v, &data[size_t(c)][p], sizeof v);
            return v;
        };
        // Pixels to separate: not empty, and without a tone yet (kNoTone < 0) when the stack
        // has tone channels.
        std::vector<size_t> todo;
        for (size_t p = 0; p < n; ++p) {
            const bool empty = object >= 0 && data[size_t(object)][p] == 0;
            if (tonesPresent && (empty || !(f(toneIndex[0], p) < 0.0f))) continue;
            if (!tonesPresent && empty) {
                for (size_t c = 0; c < 5; ++c) {
                    const float zero = 0.0f;
                    std::memcpy(&data[size_t(toneIndex[c])][p], &zero, sizeof zero);
                }
                continue;
            }
            todo.push_back(p);
        }
        rgba.resize(todo.size());
        tone.resize(todo.size());
        for (size_t j = 0; j < todo.size(); ++j) {
            const size_t p = todo[j];
            rgba[j] = {f(r, p), f(g, p), f(b, p), a >= 0 ? f(a, p) : 1.0f};
        }
        separator.rgbaToTone(rgba.data(), todo.size(), tone.data());
        for (size_t j = 0; j < todo.size(); ++j)
            for (size_t c = 0; c < 5; ++c)
                std::memcpy(&data[size_t(toneIndex[c])][todo[j]], &tone[j][c], sizeof(float));
        mapped += todo.size();
        std::vector<const void*> ptrs;
        for (const auto& d : data)
            ptrs.push_back(d.data());
        writer.writeSlice(z, ptrs);
    }
    writer.finish();
    return mapped;
}

} // namespace metamer
