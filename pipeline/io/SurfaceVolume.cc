#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/core/Version.h>
#include <metamer/io/SurfaceVolume.h>
#include <metamer/io/VdbFile.h>

#include <nlohmann/json.hpp>
#include <openvdb/io/File.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>
#include <string_view>
#include <vector>

namespace metamer {

namespace {

std::once_flag sInitOnce;

void initVdb() {
    std::call_once(sInitOnce, [] { openvdb::initialize(); });
}

// OpenVDB's header: magic (8), file version (4), library version (8), has-offsets flag (1), then
// the file's UUID as 36 ASCII characters.
constexpr std::streamoff kUuidOffset = 21;
constexpr size_t kUuidLength = 36;

uint64_t fnv1a(std::string_view bytes, uint64_t h) {
    for (unsigned char c : bytes)
        h = (h ^ c) * 0x100000001b3ull;
    return h;
}

} // namespace

openvdb::math::Transform::Ptr printTransform(const glm::dvec3& voxelSize,
                                             const glm::dvec3& originMm) {
    openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
    m.preScale(openvdb::Vec3d(voxelSize.x, voxelSize.y, voxelSize.z));
    m.postTranslate(openvdb::Vec3d(originMm.x + 0.5 * voxelSize.x, originMm.y + 0.5 * voxelSize.y,
                                   originMm.z + 0.5 * voxelSize.z));
    return openvdb::math::Transform::createLinearTransform(m);
}

void makeVdbUuidDeterministic(const std::string& path) {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    if (!f) throw InputError("write " + path + ": cannot reopen it: " + std::strerror(errno));
    char head[kUuidOffset + kUuidLength];
    if (!f.read(head, sizeof head) || head[size_t(kUuidOffset) + 8] != '-')
        throw Error("write " + path + ": unexpected OpenVDB header layout");
    // Two passes over the body, streamed (the file may be larger than memory).
    const auto hashBody = [&](uint64_t h) {
        f.clear();
        f.seekg(kUuidOffset + std::streamoff(kUuidLength));
        std::vector<char> buf(size_t(1) << 20);
        while (f.read(buf.data(), std::streamsize(buf.size())) || f.gcount() > 0) {
            h = fnv1a(std::string_view(buf.data(), size_t(f.gcount())), h);
            if (f.eof()) break;
        }
        if (f.bad()) throw InputError("write " + path + ": cannot read it back");
        return h;
    };
    const uint64_t a = hashBody(0xcbf29ce484222325ull);
    const uint64_t b = hashBody(a ^ 0x9e3779b97f4a7c15ull);
    char uuid[40];
    // Version-8 (custom) UUID layout: 8-4-4-4-12 hex digits.
    std::snprintf(uuid, sizeof uuid, "%08x-%04x-8%03x-%04x-%012llx", unsigned(a >> 32),
                  unsigned((a >> 16) & 0xffff), unsigned(a & 0xfff),
                  unsigned(0x8000 | ((b >> 48) & 0x3fff)),
                  static_cast<unsigned long long>(b & 0xffffffffffffull));
    f.clear();
    f.seekp(kUuidOffset);
    f.write(uuid, kUuidLength);
    f.flush();
    if (!f)
        throw InputError("write " + path +
                         ": cannot finish the file header: " + std::strerror(errno));
    f.close();
    if (f.fail()) throw InputError("write " + path + ": cannot finish it: " + std::strerror(errno));
}

void SurfaceRgba::add(const openvdb::Coord& origin, const std::array<uint64_t, 8>& mask,
                      const glm::vec4* rgba, size_t count) {
    leaves.push_back({origin, mask, uint64_t(values.size())});
    values.insert(values.end(), rgba, rgba + count);
}

namespace {

// Leaves in (z, y, x) order of their origins, the order of the payload table: lookups in that
// order find their leaf at the hint or just after it.
bool zyxLess(const openvdb::Coord& a, const openvdb::Coord& b) {
    if (a.z() != b.z()) return a.z() < b.z();
    if (a.y() != b.y()) return a.y() < b.y();
    return a.x() < b.x();
}

} // namespace

void SurfaceRgba::finish() {
    std::sort(leaves.begin(), leaves.end(),
              [](const Leaf& a, const Leaf& b) { return zyxLess(a.origin, b.origin); });
}

const glm::vec4* SurfaceRgba::find(const openvdb::Coord& ijk, size_t& hint) const {
    const openvdb::Coord origin(ijk.x() & ~7, ijk.y() & ~7, ijk.z() & ~7);
    if (hint + 1 < leaves.size() && leaves[hint + 1].origin == origin) {
        ++hint;
    } else if (hint >= leaves.size() || leaves[hint].origin != origin) {
        const auto it = std::lower_bound(
            leaves.begin(), leaves.end(), origin,
            [](const Leaf& l, const openvdb::Coord& c) { return zyxLess(l.origin, c); });
        if (it == leaves.end() || it->origin != origin) return nullptr;
        hint = size_t(it - leaves.begin());
    }
    const Leaf& leaf = leaves[hint];
    const unsigned offset =
        unsigned(ijk.x() & 7) << 6 | unsigned(ijk.y() & 7) << 3 | unsigned(ijk.z() & 7);
    const unsigned word = offset >> 6, bit = offset & 63;
    if (!(leaf.mask[word] >> bit & 1)) return nullptr;
    uint64_t rank = leaf.first;
    for (unsigned w = 0; w < word; ++w)
        rank += uint64_t(__builtin_popcountll(leaf.mask[w]));
    rank += uint64_t(__builtin_popcountll(leaf.mask[word] & ((uint64_t(1) << bit) - 1)));
    return &values[rank];
}

const glm::vec4& SurfaceRgba::at(const openvdb::Coord& ijk, size_t& hint) const {
    if (const glm::vec4* v = find(ijk, hint)) return *v;
    throw Error("internal error: surface voxel (" + std::to_string(ijk.x()) + ", " +
                std::to_string(ijk.y()) + ", " + std::to_string(ijk.z()) +
                ") has no entry in the surface RGBA table");
}

void writeSurfaceVolume(const std::string& path, const SurfaceVolume& volume,
                        const std::string& commandLine) {
    initVdb();
    if (volume.surfaceRgba)
        throw Error("write " + path +
                    ": this surface volume keeps its RGBA outside the color "
                    "and alpha grids (voxelized for a print in one process) and cannot be written");
    openvdb::GridPtrVec grids{volume.object, volume.surface, volume.color, volume.alpha};
    for (const auto& g : volume.solids)
        grids.push_back(g);
    for (size_t c = 0; c < 5; ++c)
        if (volume.tone[c]) {
            volume.tone[c]->setName(kToneGridNames[c]);
            grids.push_back(volume.tone[c]);
        }

    openvdb::MetaMap meta;
    meta.insertMeta("metamer:format", openvdb::StringMetadata("surface"));
    meta.insertMeta("metamer:version", openvdb::StringMetadata(kVersion));
    meta.insertMeta("metamer:command_line", openvdb::StringMetadata(commandLine));
    meta.insertMeta("metamer:units", openvdb::StringMetadata("mm"));
    meta.insertMeta("metamer:voxel_size_mm",
                    openvdb::Vec3DMetadata(openvdb::Vec3d(volume.voxelSize.x, volume.voxelSize.y,
                                                          volume.voxelSize.z)));
    meta.insertMeta("metamer:origin_mm",
                    openvdb::Vec3DMetadata(
                        openvdb::Vec3d(volume.originMm.x, volume.originMm.y, volume.originMm.z)));
    meta.insertMeta("metamer:dims", openvdb::Vec3IMetadata(openvdb::Vec3i(
                                        volume.dims.x, volume.dims.y, volume.dims.z)));
    nlohmann::ordered_json objects = nlohmann::ordered_json::array();
    for (const auto& o : volume.objects)
        objects.push_back({{"id", o.id},
                           {"name", o.name},
                           {"priority", o.priority},
                           {"source", o.source},
                           {"owned_voxels", o.ownedVoxels},
                           {"surface_voxels", o.surfaceVoxels},
                           {"solid_grid", o.hasSolidGrid},
                           {"boundary_shared", o.boundaryShared}});
    meta.insertMeta("metamer:objects", openvdb::StringMetadata(objects.dump()));

    AtomicOutput out(path);
    writeVdbFile(path, out.tempPath(), grids, meta);
    out.commit();
}

namespace {

template <typename GridT>
typename GridT::Ptr requireGrid(openvdb::io::File& file, const std::string& path,
                                const std::string& name, const char* type, bool layoutOnly) {
    if (!file.hasGrid(name))
        throw InputError("read " + path + ": not a surface.vdb: it has no '" + name + "' grid");
    // Layout only: the descriptor, transform and metadata, over an empty tree.
    auto base = layoutOnly ? file.readGridMetadata(name) : file.readGrid(name);
    auto grid = openvdb::gridPtrCast<GridT>(base);
    if (!grid)
        throw InputError("read " + path + ": grid '" + name + "' is " + base->valueType() +
                         ", expected " + type);
    return grid;
}

SurfaceVolume readSurfaceVolumeAs(const std::string& path, bool layoutOnly) {
    initVdb();
    SurfaceVolume v;
    checkVdbFile(path);
    try {
        openvdb::io::File file(inputPath(path));
        file.open(/*delayLoad=*/false);
        const openvdb::MetaMap::Ptr meta = file.getMetadata();
        const auto format = meta->getMetadata<openvdb::StringMetadata>("metamer:format");
        if (!format || format->value() != "surface")
            throw InputError("read " + path +
                             ": not a Metamer surface.vdb (no "
                             "metamer:format = surface metadata)");
        const auto voxel = meta->getMetadata<openvdb::Vec3DMetadata>("metamer:voxel_size_mm");
        const auto origin = meta->getMetadata<openvdb::Vec3DMetadata>("metamer:origin_mm");
        const auto dims = meta->getMetadata<openvdb::Vec3IMetadata>("metamer:dims");
        const auto objects = meta->getMetadata<openvdb::StringMetadata>("metamer:objects");
        if (!voxel || !origin || !dims || !objects)
            throw InputError("read " + path + ": surface.vdb metadata is incomplete");
        for (int a = 0; a < 3; ++a) {
            v.voxelSize[a] = voxel->value()[a];
            v.originMm[a] = origin->value()[a];
            v.dims[a] = dims->value()[a];
            if (!(v.voxelSize[a] > 0) || v.dims[a] <= 0)
                throw InputError("read " + path + ": invalid voxel size or dimensions");
        }
        nlohmann::json list;
        try {
            list = nlohmann::json::parse(objects->value());
            for (const auto& o : list) {
                ObjectInfo info;
                info.id = o.at("id").get<int32_t>();
                info.name = o.at("name").get<std::string>();
                info.priority = o.at("priority").get<int>();
                info.source = o.at("source").get<std::string>();
                info.ownedVoxels = o.at("owned_voxels").get<uint64_t>();
                info.surfaceVoxels = o.at("surface_voxels").get<uint64_t>();
                info.hasSolidGrid = o.at("solid_grid").get<bool>();
                info.boundaryShared = o.value("boundary_shared", false);
                v.objects.push_back(info);
            }
        } catch (const nlohmann::json::exception& e) {
            throw InputError("read " + path +
                             ": metamer:objects metadata is malformed: " + excerpt(e.what(), 300));
        }
        v.object = requireGrid<openvdb::Int32Grid>(file, path, "object", "int32", layoutOnly);
        v.surface = requireGrid<openvdb::BoolGrid>(file, path, "surface", "bool", layoutOnly);
        v.color = requireGrid<openvdb::Vec3SGrid>(file, path, "color", "vec3s", layoutOnly);
        v.alpha = requireGrid<openvdb::FloatGrid>(file, path, "alpha", "float", layoutOnly);
        for (const auto& o : v.objects)
            if (o.hasSolidGrid)
                v.solids.push_back(requireGrid<openvdb::BoolGrid>(
                    file, path, "solid." + std::to_string(o.id), "bool", layoutOnly));
        int tones = 0;
        for (size_t c = 0; c < 5; ++c)
            if (file.hasGrid(kToneGridNames[c])) {
                v.tone[c] = requireGrid<openvdb::FloatGrid>(file, path, kToneGridNames[c], "float",
                                                            layoutOnly);
                ++tones;
            }
        if (tones != 0 && tones != 5)
            throw InputError("read " + path + ": it has " + std::to_string(tones) +
                             " of the five tone grids (tone_c, tone_m, tone_y, tone_k, "
                             "tone_gamma); give all five or none");
        file.close();
    } catch (const openvdb::Exception& e) {
        throw InputError("read " + path +
                         ": cannot read it as an OpenVDB file; it is damaged, "
                         "truncated or not a VDB (OpenVDB: " +
                         excerpt(e.what(), 300) + ")");
    }
    v.transform = printTransform(v.voxelSize, v.originMm);
    std::vector<openvdb::GridBase::Ptr> all{v.object, v.surface, v.color, v.alpha};
    all.insert(all.end(), v.solids.begin(), v.solids.end());
    if (v.hasTone()) all.insert(all.end(), v.tone.begin(), v.tone.end());
    for (const auto& g : all)
        if (!(g->transform() == *v.transform))
            throw InputError("read " + path + ": grid '" + g->getName() +
                             "' has a transform that does not match the file's voxel size and "
                             "origin");
    return v;
}

} // namespace

SurfaceVolume readSurfaceVolume(const std::string& path) {
    return readSurfaceVolumeAs(path, /*layoutOnly=*/false);
}

SurfaceVolume readSurfaceVolumeLayout(const std::string& path) {
    return readSurfaceVolumeAs(path, /*layoutOnly=*/true);
}

openvdb::GridBase::Ptr readSurfaceGrid(const std::string& path, const std::string& name,
                                       bool delayLoad) {
    initVdb();
    checkVdbFile(path, /*forDelayedLoading=*/delayLoad);
    try {
        openvdb::io::File file(inputPath(path));
        file.setCopyMaxBytes(0); // map the file itself: a private copy would cost its size again
        file.open(delayLoad);
        if (!file.hasGrid(name))
            throw InputError("read " + path + ": it has no '" + name + "' grid");
        openvdb::GridBase::Ptr grid = file.readGrid(name);
        file.close(); // a delayed grid keeps the mapping alive
        return grid;
    } catch (const openvdb::Exception& e) {
        throw InputError("read " + path + ": cannot read grid '" + excerpt(name) +
                         "' (OpenVDB: " + excerpt(e.what(), 300) + ")");
    }
}

} // namespace metamer
