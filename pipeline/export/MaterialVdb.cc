// material.vdb: the Int32 `material` grid (plus the optional density/color preview grids),
// assembled from slices 8 at a time (one leaf layer), and read back slice by slice.
#include "MaterialBackends.h"

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/core/Version.h>
#include <metamer/io/SurfaceVolume.h>
#include <metamer/io/VdbFile.h>

#include <openvdb/io/File.h>
#include <openvdb/tools/Dense.h>
#include <openvdb/tools/Prune.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <map>
#include <mutex>

namespace metamer {
namespace detail {

namespace {

constexpr int kLeaf = 8; // OpenVDB leaf edge

/// sRGB 0..255 → linear 0..1 (Blender and Houdini treat grid colours as scene-linear).
float srgbToLinear(uint8_t v) {
    const double c = v / 255.0;
    return float(c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4));
}

/// One 8-slice layer of leaves, filled by concurrent writeSlice calls.
struct Block {
    std::vector<uint8_t> voxels; // 8 slices of W*H, slice dz at dz*W*H
    int32_t expected = 0;        // slices of this block inside [zBegin, zEnd)
    int32_t filled = 0;
};

class VdbSink final : public MaterialSink {
public:
    VdbSink(const std::string& path, const MaterialVolumeInfo& info, const std::string& commandLine,
            bool preview, int32_t zBegin, int32_t zEnd)
        : mOutput(path), mInfo(info), mCommandLine(commandLine), mPreview(preview), mZBegin(zBegin),
          mZEnd(zEnd) {
        openvdb::initialize();
        mMaterial = openvdb::Int32Grid::create(0);
        if (mPreview) {
            mDensity = openvdb::FloatGrid::create(0.0f);
            mColor = openvdb::Vec3SGrid::create(openvdb::Vec3s(0.0f));
            mDensityOf.assign(256, 0.0f);
            mColorOf.assign(256, openvdb::Vec3s(0.0f));
            for (size_t i = 0; i < info.materials.size(); ++i) {
                const auto& c = info.materials[i].rgba;
                mDensityOf[i + 1] = c[3] / 255.0f;
                mColorOf[i + 1] =
                    openvdb::Vec3s(srgbToLinear(c[0]), srgbToLinear(c[1]), srgbToLinear(c[2]));
            }
        }
    }

    void write(int32_t z, const uint8_t* material) override {
        const size_t n = size_t(mInfo.dims.x) * size_t(mInfo.dims.y);
        const int32_t b = z / kLeaf;
        Block* block = nullptr;
        {
            std::lock_guard<std::mutex> lock(mBlocksMutex);
            auto& slot = mBlocks[b];
            if (!slot) {
                slot = std::make_unique<Block>();
                slot->voxels.assign(n * kLeaf, 0);
                const int32_t lo = std::max(mZBegin, b * kLeaf);
                const int32_t hi = std::min(mZEnd, b * kLeaf + kLeaf);
                slot->expected = hi - lo;
            }
            block = slot.get();
        }
        std::copy(material, material + n, block->voxels.begin() + long(size_t(z % kLeaf) * n));
        bool complete = false;
        {
            std::lock_guard<std::mutex> lock(mBlocksMutex);
            complete = ++block->filled == block->expected;
        }
        if (!complete) return;
        convert(b, *block);
        std::lock_guard<std::mutex> lock(mBlocksMutex);
        mBlocks.erase(b);
    }

    void finish() override {
        if (!mBlocks.empty()) throw Error("write " + mOutput.finalPath() + ": slices missing");
        openvdb::tools::prune(mMaterial->tree());
        const auto transform = printTransform(mInfo.voxelSize, mInfo.originMm);
        openvdb::GridPtrVec grids;
        auto add = [&](openvdb::GridBase::Ptr g, const char* name) {
            g->setName(name);
            g->setTransform(transform);
            grids.push_back(g);
        };
        add(mMaterial, "material");
        if (mPreview) {
            openvdb::tools::prune(mDensity->tree());
            openvdb::tools::prune(mColor->tree());
            mDensity->setGridClass(openvdb::GRID_FOG_VOLUME);
            add(mDensity, "density");
            add(mColor, "color");
            // Houdini's volume shaders look for "Cd"; a shallow copy shares the tree, and the
            // file stores it as an instance, so it costs no space.
            add(mColor->copyGrid(), "Cd");
        }
        openvdb::MetaMap meta;
        meta.insertMeta("metamer:format", openvdb::StringMetadata("materials"));
        meta.insertMeta("metamer:version", openvdb::StringMetadata(kVersion));
        meta.insertMeta("metamer:command_line", openvdb::StringMetadata(mCommandLine));
        meta.insertMeta("metamer:units", openvdb::StringMetadata("mm"));
        meta.insertMeta("metamer:voxel_size_mm",
                        openvdb::Vec3DMetadata(openvdb::Vec3d(mInfo.voxelSize.x, mInfo.voxelSize.y,
                                                              mInfo.voxelSize.z)));
        meta.insertMeta("metamer:origin_mm",
                        openvdb::Vec3DMetadata(
                            openvdb::Vec3d(mInfo.originMm.x, mInfo.originMm.y, mInfo.originMm.z)));
        meta.insertMeta("metamer:dims", openvdb::Vec3IMetadata(openvdb::Vec3i(
                                            mInfo.dims.x, mInfo.dims.y, mInfo.dims.z)));
        meta.insertMeta("metamer:z_range", openvdb::Vec2IMetadata(openvdb::Vec2i(mZBegin, mZEnd)));
        meta.insertMeta("metamer:materials",
                        openvdb::StringMetadata(materialsToJson(mInfo.materials).dump()));
        meta.insertMeta(
            "metamer:metadata",
            openvdb::StringMetadata(
                (mInfo.metadata.is_null() ? nlohmann::json::object() : mInfo.metadata).dump()));
        writeVdbFile(mOutput.finalPath(), mOutput.tempPath(), grids, meta);
        mOutput.commit();
    }

private:
    struct Nodes {
        openvdb::Int32Tree::LeafNodeType* material = nullptr;
        openvdb::FloatTree::LeafNodeType* density = nullptr;
        openvdb::Vec3STree::LeafNodeType* color = nullptr;
        uint8_t tile = 0; // uniform non-empty leaf: its material (no nodes)
    };

    /// Turns one complete 8-slice layer into leaves (or leaf-sized tiles where uniform).
    void convert(int32_t b, const Block& block) {
        const int32_t W = mInfo.dims.x, H = mInfo.dims.y;
        const int32_t bw = (W + kLeaf - 1) / kLeaf, bh = (H + kLeaf - 1) / kLeaf;
        const size_t n = size_t(W) * size_t(H);
        std::vector<Nodes> nodes(size_t(bw) * size_t(bh));
        tbb::parallel_for(0, bw * bh, [&](int i) {
            const int32_t bx = i % bw, by = i / bw;
            uint8_t v[kLeaf * kLeaf * kLeaf]; // VDB leaf order: x, then y, then z fastest
            for (int x = 0; x < kLeaf; ++x)
                for (int y = 0; y < kLeaf; ++y)
                    for (int dz = 0; dz < kLeaf; ++dz) {
                        const int32_t gx = bx * kLeaf + x, gy = by * kLeaf + y;
                        v[(x << 6) | (y << 3) | dz] =
                            gx < W && gy < H
                                ? block.voxels[size_t(dz) * n + size_t(gy) * size_t(W) + size_t(gx)]
                                : 0;
                    }
            const bool uniform = std::all_of(v, v + 512, [&](uint8_t m) { return m == v[0]; });
            Nodes& out = nodes[size_t(i)];
            if (uniform) {
                out.tile = v[0];
                return;
            }
            const openvdb::Coord origin(bx * kLeaf, by * kLeaf, b * kLeaf);
            out.material = new openvdb::Int32Tree::LeafNodeType(origin, 0);
            if (mPreview) {
                out.density = new openvdb::FloatTree::LeafNodeType(origin, 0.0f);
                out.color = new openvdb::Vec3STree::LeafNodeType(origin, openvdb::Vec3s(0.0f));
            }
            for (openvdb::Index o = 0; o < 512; ++o) {
                if (!v[o]) continue;
                out.material->setValueOn(o, v[o]);
                if (mPreview) {
                    out.density->setValueOn(o, mDensityOf[v[o]]);
                    out.color->setValueOn(o, mColorOf[v[o]]);
                }
            }
        });
        std::lock_guard<std::mutex> lock(mGridMutex);
        for (size_t i = 0; i < nodes.size(); ++i) {
            const Nodes& nd = nodes[i];
            if (nd.material) {
                mMaterial->tree().addLeaf(nd.material);
                if (mPreview) {
                    mDensity->tree().addLeaf(nd.density);
                    mColor->tree().addLeaf(nd.color);
                }
            } else if (nd.tile) {
                const openvdb::Coord xyz(int32_t(i % size_t(bw)) * kLeaf,
                                         int32_t(i / size_t(bw)) * kLeaf, b * kLeaf);
                mMaterial->tree().addTile(/*level=*/1, xyz, int32_t(nd.tile), /*active=*/true);
                if (mPreview) {
                    mDensity->tree().addTile(1, xyz, mDensityOf[nd.tile], true);
                    mColor->tree().addTile(1, xyz, mColorOf[nd.tile], true);
                }
            }
        }
    }

    AtomicOutput mOutput;
    MaterialVolumeInfo mInfo;
    std::string mCommandLine;
    bool mPreview;
    int32_t mZBegin, mZEnd;
    std::mutex mBlocksMutex, mGridMutex;
    std::map<int32_t, std::unique_ptr<Block>> mBlocks;
    openvdb::Int32Grid::Ptr mMaterial;
    openvdb::FloatGrid::Ptr mDensity;
    openvdb::Vec3SGrid::Ptr mColor;
    std::vector<float> mDensityOf;
    std::vector<openvdb::Vec3s> mColorOf;
};

template <typename MetaT>
auto requireMeta(const openvdb::MetaMap& meta, const std::string& key, const std::string& where) {
    const auto typed = meta.getMetadata<MetaT>(key);
    if (!typed) throw InputError(where + ": metadata " + key + " is missing or has the wrong type");
    return typed->value();
}

class VdbSource final : public MaterialSource {
public:
    explicit VdbSource(const std::string& path) : mPath(path) {
        openvdb::initialize();
        const std::string where = "read materials: " + path;
        openvdb::MetaMap::Ptr meta;
        checkVdbFile(path);
        try {
            openvdb::io::File file(inputPath(path));
            file.open(/*delayLoad=*/false);
            meta = file.getMetadata();
            const auto format =
                meta ? meta->getMetadata<openvdb::StringMetadata>("metamer:format") : nullptr;
            if (!format || format->value() != "materials")
                throw InputError(where + ": not a material.vdb (metamer:format is not "
                                         "\"materials\")");
            if (!file.hasGrid("material")) throw InputError(where + ": it has no 'material' grid");
            auto base = file.readGrid("material");
            mGrid = openvdb::gridPtrCast<openvdb::Int32Grid>(base);
            if (!mGrid)
                throw InputError(where + ": grid 'material' is " + base->valueType() +
                                 ", expected int32");
            file.close();
        } catch (const openvdb::Exception& e) {
            throw InputError(where + ": " + excerpt(e.what(), 300));
        }
        const openvdb::Vec3d vs =
            requireMeta<openvdb::Vec3DMetadata>(*meta, "metamer:voxel_size_mm", where);
        const openvdb::Vec3d o =
            requireMeta<openvdb::Vec3DMetadata>(*meta, "metamer:origin_mm", where);
        const openvdb::Vec3i d = requireMeta<openvdb::Vec3IMetadata>(*meta, "metamer:dims", where);
        const openvdb::Vec2i zr =
            requireMeta<openvdb::Vec2IMetadata>(*meta, "metamer:z_range", where);
        info.voxelSize = {vs.x(), vs.y(), vs.z()};
        info.originMm = {o.x(), o.y(), o.z()};
        info.dims = {d.x(), d.y(), d.z()};
        zBegin = zr.x();
        zEnd = zr.y();
        try {
            info.materials =
                materialsFromJson(nlohmann::json::parse(requireMeta<openvdb::StringMetadata>(
                                      *meta, "metamer:materials", where)),
                                  where);
            info.metadata = nlohmann::json::parse(
                requireMeta<openvdb::StringMetadata>(*meta, "metamer:metadata", where));
        } catch (const nlohmann::json::exception& e) {
            throw InputError(where + ": metadata is not valid JSON: " + e.what());
        }
        commandLine = requireMeta<openvdb::StringMetadata>(*meta, "metamer:command_line", where);
        try {
            validateMaterialVolumeInfo(info, where);
        } catch (const UsageError& e) {
            throw InputError(e.what());
        }
        if (zBegin < 0 || zEnd > info.dims.z || zEnd <= zBegin)
            throw InputError(where + ": metamer:z_range does not lie in 0.." +
                             std::to_string(info.dims.z));
        if (!(mGrid->transform() == *printTransform(info.voxelSize, info.originMm)))
            throw InputError(where + ": grid 'material' has a transform that does not match the "
                                     "file's voxel size and origin");
        const openvdb::CoordBBox box = mGrid->evalActiveVoxelBoundingBox();
        if (!box.empty() &&
            (box.min().x() < 0 || box.min().y() < 0 || box.min().z() < zBegin ||
             box.max().x() >= info.dims.x || box.max().y() >= info.dims.y || box.max().z() >= zEnd))
            throw InputError(where + ": grid 'material' has voxels outside the " +
                             std::to_string(info.dims.x) + " x " + std::to_string(info.dims.y) +
                             " x slices " + std::to_string(zBegin) + ".." +
                             std::to_string(zEnd - 1) + " box");
        int32_t lo = 0, hi = 0;
        mGrid->evalMinMax(lo, hi);
        if (lo < 0 || hi > int32_t(info.materials.size()))
            throw InputError(where + ": grid 'material' holds index " +
                             std::to_string(lo < 0 ? lo : hi) + ", but the table has " +
                             std::to_string(info.materials.size()) + " materials");
    }

    void read(int32_t z, uint8_t* out) const override {
        const int32_t W = info.dims.x, H = info.dims.y;
        const openvdb::CoordBBox box(openvdb::Coord(0, 0, z), openvdb::Coord(W - 1, H - 1, z));
        std::vector<int32_t> values(size_t(W) * size_t(H));
        // LayoutXYZ: x varies fastest, the slice order the rest of the pipeline uses.
        openvdb::tools::Dense<int32_t, openvdb::tools::LayoutXYZ> dense(box, values.data());
        openvdb::tools::copyToDense(*mGrid, dense, /*serial=*/true);
        for (size_t p = 0; p < values.size(); ++p)
            out[p] = uint8_t(values[p]);
    }

private:
    std::string mPath;
    openvdb::Int32Grid::Ptr mGrid;
};

} // namespace

std::unique_ptr<MaterialSink> makeVdbSink(const std::string& path, const MaterialVolumeInfo& info,
                                          const std::string& commandLine, bool previewGrids,
                                          int32_t zBegin, int32_t zEnd) {
    return std::make_unique<VdbSink>(path, info, commandLine, previewGrids, zBegin, zEnd);
}

std::unique_ptr<MaterialSource> openVdbSource(const std::string& path) {
    return std::make_unique<VdbSource>(path);
}

} // namespace detail
} // namespace metamer
