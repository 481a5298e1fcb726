#include <metamer/core/Error.h>
#include <metamer/core/Version.h>
#include <metamer/io/SliceStackWriter.h>

#include <OpenImageIO/imageio.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

namespace metamer {

namespace fs = std::filesystem;

std::string sliceFileName(int32_t z) {
    char name[64];
    std::snprintf(name, sizeof name, "slice_%06d.exr", z);
    return name;
}

SliceStackWriter::SliceStackWriter(const std::string& folder, glm::ivec3 dims, glm::dvec3 voxelSize,
                                   glm::dvec3 originMm, std::vector<SliceChannel> channels,
                                   const std::string& producer, nlohmann::json extra)
    : mOutput((fs::path(folder).has_filename() ? fs::path(folder) : fs::path(folder).parent_path())
                  .string(),
              /*directory=*/true),
      mDims(dims), mVoxel(voxelSize), mOrigin(originMm), mChannels(std::move(channels)),
      mProducer(producer), mExtra(std::move(extra)) {
    if (fs::exists(mOutput.finalPath()) && !fs::is_directory(mOutput.finalPath()))
        throw InputError("write slice stack: " + mOutput.finalPath() +
                         " exists and is not a folder");
}

void SliceStackWriter::writeSlice(int32_t z, const std::vector<const void*>& channels) {
    if (channels.size() != mChannels.size()) throw Error("write slice stack: wrong channel count");
    const size_t n = size_t(mDims.x) * size_t(mDims.y);
    const size_t nc = mChannels.size();
    // Interleave into one 32-bit buffer; EXR stores each channel in its own type.
    std::vector<uint32_t> pixels(n * nc);
    for (size_t c = 0; c < nc; ++c) {
        const uint32_t* src = static_cast<const uint32_t*>(channels[c]);
        for (size_t p = 0; p < n; ++p)
            pixels[p * nc + c] = src[p];
    }
    OIIO::ImageSpec spec(mDims.x, mDims.y, int(nc), OIIO::TypeDesc::FLOAT);
    spec.channelnames.clear();
    spec.channelformats.clear();
    for (const auto& ch : mChannels) {
        spec.channelnames.push_back(ch.name);
        spec.channelformats.push_back(ch.integer ? OIIO::TypeDesc::UINT32 : OIIO::TypeDesc::FLOAT);
    }
    spec.alpha_channel = -1;
    spec.attribute("compression", "zip");
    spec.attribute("metamer:z", z);
    // OIIO stamps the current time unless DateTime is set; an empty one keeps the bytes a
    // function of the inputs alone.
    spec.attribute("DateTime", "");
    const std::string path = (fs::path(mOutput.tempPath()) / sliceFileName(z)).string();
    auto out = OIIO::ImageOutput::create(path);
    if (!out || !out->open(path, spec))
        throw InputError("write slice stack: " + path + ": " +
                         (out ? out->geterror() : OIIO::geterror()));
    // Native per-channel layout: the buffer's bytes are exactly the channel formats in order.
    if (!out->write_image(OIIO::TypeDesc::UNKNOWN, pixels.data()) || !out->close())
        throw InputError("write slice stack: " + path + ": " + out->geterror());
    mFirst = std::min(mFirst, z);
    mLast = std::max(mLast, z);
    ++mCount;
}

void SliceStackWriter::finish() {
    nlohmann::ordered_json m;
    m["format"] = "metamer slice stack";
    m["producer"] = mProducer;
    m["version"] = kVersion;
    m["size"] = {mDims.x, mDims.y, mDims.z};
    m["voxel_size_mm"] = {mVoxel.x, mVoxel.y, mVoxel.z};
    m["origin_mm"] = {mOrigin.x, mOrigin.y, mOrigin.z};
    nlohmann::ordered_json channels = nlohmann::ordered_json::array();
    for (const auto& c : mChannels)
        channels.push_back({{"name", c.name}, {"type", c.integer ? "uint32" : "float32"}});
    m["channels"] = channels;
    m["slice_count"] = mCount;
    m["first_slice"] = mCount ? mFirst : 0;
    m["last_slice"] = mCount ? mLast : -1;
    m["slice_file_pattern"] = "slice_%06d.exr";
    for (auto it = mExtra.begin(); it != mExtra.end(); ++it)
        m[it.key()] = it.value();
    const std::string text = m.dump(2) + "\n";
    writeFileChecked((fs::path(mOutput.tempPath()) / "manifest.json").string(), text.data(),
                     text.size(), "write slice stack");
    mOutput.commit();
}

} // namespace metamer
