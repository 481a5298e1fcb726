// The halftoner's three inputs behind one slice-by-slice view. A surface is streamed (the
// slice stream's payload tones are used in place); volumes and slice stacks are read one slice
// at a time into planar buffers, so memory stays O(W·H) apart from a volume.vdb's own grids.
#include <metamer/halftone/HalftoneInput.h>

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/core/Memory.h>
#include <metamer/io/SurfaceVolume.h>
#include <metamer/io/VdbFile.h>
#include <metamer/slab/SliceStream.h>

#include <OpenImageIO/imageio.h>
#include <nlohmann/json.hpp>
#include <openvdb/io/File.h>
#include <openvdb/tools/Dense.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>

namespace metamer {

namespace fs = std::filesystem;

namespace {

const std::array<const char*, 5>& toneNames() {
    return kToneGridNames;
}

/// Planar buffers of one slice.
struct PlanarSlice {
    std::vector<int32_t> object;
    std::vector<float> distance;
    std::array<std::vector<float>, 5> tone;

    void resize(size_t n) {
        object.resize(n);
        distance.resize(n);
        for (auto& t : tone)
            t.resize(n);
    }
    HalftoneSlice view(int32_t z) const {
        HalftoneSlice s;
        s.z = z;
        s.object = object.data();
        s.distance = distance.data();
        for (size_t c = 0; c < 5; ++c)
            s.tonePlanes[c] = tone[c].data();
        return s;
    }
};

std::string vdbFormat(const std::string& path) {
    openvdb::initialize();
    checkVdbFile(path);
    try {
        openvdb::io::File file(inputPath(path));
        file.open(/*delayLoad=*/false);
        const auto meta = file.getMetadata();
        file.close();
        const auto format = meta->getMetadata<openvdb::StringMetadata>("metamer:format");
        return format ? format->value() : "";
    } catch (const openvdb::Exception& e) {
        throw InputError(
            path + ": cannot read it as an OpenVDB file (OpenVDB: " + excerpt(e.what(), 300) + ")");
    }
}

} // namespace

struct HalftoneInput::Impl {
    std::string path, kind;
    glm::ivec3 dims{0};
    glm::dvec3 voxel{0.0}, origin{0.0};
    int32_t zBegin = 0, zEnd = 0;
    // surface
    std::unique_ptr<SliceStream> stream;
    Slice streamed[2];
    // volume
    openvdb::FloatGrid::Ptr distance;
    openvdb::Int32Grid::Ptr object;
    std::array<openvdb::FloatGrid::Ptr, 5> tone;
    // slice stack
    int32_t firstSlice = 0, lastSlice = -1;
    PlanarSlice planar[2];

    [[noreturn]] void fail(const std::string& what) const { throw InputError(path + ": " + what); }
    [[noreturn]] void failNoTones(const std::string& what) const {
        throw MissingTonesError(path + ": " + what);
    }

    void openSurface() {
        kind = "surface";
        const SurfaceVolume v = readSurfaceVolume(path);
        if (!v.hasTone()) failNoTones("the surface has no tone grids (tone_c … tone_gamma)");
        dims = v.dims;
        voxel = v.voxelSize;
        origin = v.originMm;
        clampRange();
        SliceStreamOptions o;
        o.zBegin = zBegin;
        o.zEnd = zEnd;
        stream = std::make_unique<SliceStream>(v, o);
        const PayloadTable& p = stream->payloads();
        for (size_t k = 0; k < p.size(); ++k)
            for (size_t c = 0; c < 5; ++c) {
                const float t = p.tone[k][c];
                if (t >= 0.0f && t <= 1.0f) continue;
                const openvdb::Coord q = p.voxel[k];
                const std::string where = fmt::format("surface voxel ({}, {}, {}) of object {}",
                                                      q.x(), q.y(), q.z(), p.object[k]);
                if (t == -1.0f)
                    failNoTones(std::string(where) +
                                " has no tonal values (an object without \"cmykg\")");
                fail(std::string(where) + " has " + std::string(toneNames()[c]) + " = " +
                     std::to_string(t) + ", outside [0, 1]");
            }
    }

    void openVolume() {
        kind = "volume";
        try {
            openvdb::io::File file(inputPath(path));
            file.open(/*delayLoad=*/false);
            const auto meta = file.getMetadata();
            const auto d = meta->getMetadata<openvdb::Vec3IMetadata>("metamer:dims");
            const auto v = meta->getMetadata<openvdb::Vec3DMetadata>("metamer:voxel_size_mm");
            const auto o = meta->getMetadata<openvdb::Vec3DMetadata>("metamer:origin_mm");
            if (!d || !v || !o) fail("the volume lacks metamer:dims, voxel_size_mm or origin_mm");
            dims = glm::ivec3(d->value().x(), d->value().y(), d->value().z());
            voxel = glm::dvec3(v->value().x(), v->value().y(), v->value().z());
            origin = glm::dvec3(o->value().x(), o->value().y(), o->value().z());
            auto grid = [&](const char* name) {
                if (!file.hasGrid(name)) {
                    const bool isTone = std::string(name).rfind("tone_", 0) == 0;
                    const std::string what = std::string("the volume has no '") + name + "' grid";
                    if (isTone) failNoTones(what + " (no tonal values)");
                    fail(what);
                }
                return file.readGrid(name);
            };
            distance = openvdb::GridBase::grid<openvdb::FloatGrid>(grid("distance"));
            object = openvdb::GridBase::grid<openvdb::Int32Grid>(grid("object"));
            if (!distance || !object) fail("grid distance must be float and object int32");
            for (size_t c = 0; c < 5; ++c) {
                tone[c] = openvdb::GridBase::grid<openvdb::FloatGrid>(grid(toneNames()[c]));
                if (!tone[c]) fail(std::string("grid ") + toneNames()[c] + " must be float");
            }
            file.close();
        } catch (const openvdb::Exception& e) {
            fail(std::string("cannot read it as an OpenVDB file (OpenVDB: ") +
                 excerpt(e.what(), 300) + ")");
        }
        if (!(dims.x > 0 && dims.y > 0 && dims.z > 0)) fail("metamer:dims is not positive");
        clampRange();
    }

    void openStack() {
        kind = "slice stack";
        const fs::path manifest = fs::path(path) / "manifest.json";
        std::ifstream in(manifest);
        if (!in) fail("not a slice stack (no manifest.json) and not a .vdb file");
        nlohmann::json m;
        try {
            m = nlohmann::json::parse(in);
            if (m.value("format", "") != "metamer slice stack")
                fail("manifest.json: format is not \"metamer slice stack\"");
            // Whole numbers in range only: nlohmann converts a float such as 1e300 to int by a
            // cast, which is undefined (found by fuzz_stack).
            auto whole = [&](const nlohmann::json& j, const char* what) {
                if (!j.is_number_integer() || j.get<int64_t>() < INT32_MIN ||
                    j.get<int64_t>() > INT32_MAX)
                    fail(std::string("manifest.json: ") + what + " is not a whole number");
                return int32_t(j.get<int64_t>());
            };
            const auto& s = m.at("size");
            dims =
                glm::ivec3(whole(s.at(0), "size"), whole(s.at(1), "size"), whole(s.at(2), "size"));
            const auto& v = m.at("voxel_size_mm");
            voxel = glm::dvec3(v.at(0).get<double>(), v.at(1).get<double>(), v.at(2).get<double>());
            const auto& o = m.at("origin_mm");
            origin =
                glm::dvec3(o.at(0).get<double>(), o.at(1).get<double>(), o.at(2).get<double>());
            firstSlice = whole(m.at("first_slice"), "first_slice");
            lastSlice = whole(m.at("last_slice"), "last_slice");
            std::vector<std::string> channels;
            for (const auto& c : m.at("channels"))
                channels.push_back(c.at("name").get<std::string>());
            std::vector<std::string> needed = {"object", "distance"};
            for (const char* t : toneNames())
                needed.push_back(t);
            for (const auto& n : needed)
                if (std::find(channels.begin(), channels.end(), n) == channels.end()) {
                    const std::string what = "manifest.json: the stack has no channel '" + n + "'";
                    if (n.rfind("tone_", 0) == 0) failNoTones(what + " (no tonal values)");
                    fail(what);
                }
        } catch (const nlohmann::json::exception& e) {
            fail(std::string("manifest.json: ") + excerpt(e.what(), 300));
        }
        if (!(dims.x > 0 && dims.y > 0 && dims.z > 0)) fail("manifest.json: size is not positive");
        clampRange();
        if (zBegin < firstSlice || zEnd - 1 > lastSlice)
            fail("the stack holds slices " + std::to_string(firstSlice) + " to " +
                 std::to_string(lastSlice) + ", but slices " + std::to_string(zBegin) + " to " +
                 std::to_string(zEnd - 1) + " are needed");
    }

    void clampRange() {
        zEnd = std::min(zEnd, dims.z);
        if (zBegin < 0 || zBegin >= zEnd)
            fail("no slice in the range " + std::to_string(zBegin) + ":" + std::to_string(zEnd) +
                 " (the input has " + std::to_string(dims.z) + " slices)");
    }

    void readVolumeSlice(int32_t z, PlanarSlice& s) {
        const openvdb::CoordBBox box(openvdb::Coord(0, 0, z),
                                     openvdb::Coord(dims.x - 1, dims.y - 1, z));
        {
            openvdb::tools::Dense<int32_t, openvdb::tools::LayoutXYZ> d(box, s.object.data());
            openvdb::tools::copyToDense(*object, d);
        }
        {
            openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ> d(box, s.distance.data());
            openvdb::tools::copyToDense(*distance, d);
        }
        for (size_t c = 0; c < 5; ++c) {
            openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ> d(box, s.tone[c].data());
            openvdb::tools::copyToDense(*tone[c], d);
        }
    }

    void readStackSlice(int32_t z, PlanarSlice& s) {
        char name[32];
        std::snprintf(name, sizeof name, "slice_%06d.exr", z);
        const std::string file = (fs::path(path) / name).string();
        auto in = OIIO::ImageInput::open(file);
        if (!in) throw InputError(file + ": cannot open: " + OIIO::geterror());
        const OIIO::ImageSpec& spec = in->spec();
        if (spec.width != dims.x || spec.height != dims.y)
            throw InputError(file + ": the slice is " + std::to_string(spec.width) + " × " +
                             std::to_string(spec.height) + ", the manifest says " +
                             std::to_string(dims.x) + " × " + std::to_string(dims.y));
        auto channel = [&](const std::string& n, OIIO::TypeDesc type, void* data) {
            const auto it = std::find(spec.channelnames.begin(), spec.channelnames.end(), n);
            if (it == spec.channelnames.end()) throw InputError(file + ": no channel '" + n + "'");
            const int c = int(it - spec.channelnames.begin());
            if (!in->read_image(0, 0, c, c + 1, type, data))
                throw InputError(file + ": " + in->geterror());
        };
        channel("object", OIIO::TypeDesc::UINT32, s.object.data());
        channel("distance", OIIO::TypeDesc::FLOAT, s.distance.data());
        for (size_t c = 0; c < 5; ++c)
            channel(toneNames()[c], OIIO::TypeDesc::FLOAT, s.tone[c].data());
    }
};

HalftoneInput::HalftoneInput(const std::string& path, int32_t zBegin, int32_t zEnd)
    : mImpl(std::make_unique<Impl>()) {
    Impl& impl = *mImpl;
    impl.path = path;
    impl.zBegin = zBegin;
    impl.zEnd = zEnd;
    std::error_code ec;
    if (path != "-" && fs::is_directory(path, ec)) {
        impl.openStack();
    } else {
        if (path != "-" && !fs::exists(path, ec)) impl.fail("no such file or folder");
        const std::string format = vdbFormat(path);
        if (format == "surface")
            impl.openSurface();
        else if (format == "volume")
            impl.openVolume();
        else
            impl.fail("not a surface.vdb or volume.vdb (metamer:format is '" + format + "')");
    }
    // Two slices of planes (object, distance, five tones: 28 B a voxel) before any slice is
    // read: a header that declares more than the machine has is refused, not allocated.
    const double planeBytes = 2.0 * 28.0 * double(impl.dims.x) * double(impl.dims.y);
    if (planeBytes > 0.8 * double(availableMemoryBytes()))
        impl.fail(fmt::format("slices of {} × {} voxels need {} of memory; {} is available",
                              impl.dims.x, impl.dims.y, bytesText(planeBytes),
                              bytesText(double(availableMemoryBytes()))));
    for (auto& p : impl.planar)
        p.resize(size_t(impl.dims.x) * size_t(impl.dims.y));
}

HalftoneInput::~HalftoneInput() = default;

const std::string& HalftoneInput::kind() const {
    return mImpl->kind;
}
glm::ivec3 HalftoneInput::dims() const {
    return mImpl->dims;
}
glm::dvec3 HalftoneInput::voxelSize() const {
    return mImpl->voxel;
}
glm::dvec3 HalftoneInput::originMm() const {
    return mImpl->origin;
}

HalftoneSlice HalftoneInput::read(int32_t z, int slot) {
    Impl& impl = *mImpl;
    if (impl.stream) {
        Slice& s = impl.streamed[slot];
        if (!impl.stream->next(s) || s.z != z)
            throw Error("slices of a surface must be read in order from " +
                        std::to_string(impl.zBegin));
        return HalftoneSlice::fromStream(s, impl.stream->payloads().tone);
    }
    PlanarSlice& s = impl.planar[slot];
    if (impl.kind == "volume")
        impl.readVolumeSlice(z, s);
    else
        impl.readStackSlice(z, s);
    return s.view(z);
}

} // namespace metamer
