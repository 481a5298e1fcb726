// metamer halftone end to end: a surface with raw tones (made by the library's voxelizer),
// the same voxels as a volume.vdb written here from the slice stream (planar-tone path must
// equal the payload path), thread counts, --slices, slice-stack output, and refused inputs.
#include "../cli/CliTestUtil.h"
#include "../voxelize/VoxelizeTestUtil.h"

#include <metamer/export/MaterialStack.h>
#include <metamer/io/SurfaceVolume.h>
#include <metamer/io/TextureSampler.h>
#include <metamer/slab/SliceStream.h>
#include <metamer/voxelize/Voxelize.h>

#include <openvdb/io/File.h>

namespace metamer {
namespace {

using test::CliSandbox;
using test::contains;

/// A box with a nested sphere, both with raw tones; dims ≈ 40 × 20 × 60.
SurfaceVolume toneSurface(bool coreTones = true) {
    std::vector<VoxelizeObject> objects(2);
    objects[0].name = objects[0].source = "box";
    objects[0].mesh = test::makeBox({0, 0, 0}, {1.6, 1.6, 1.5});
    objects[0].cmykg = std::array<float, 5>{0.1f, 0.5f, 0.2f, 0.0f, 0.3f};
    objects[1].name = objects[1].source = "core";
    objects[1].mesh = test::makeSphere({0.8, 0.8, 0.75}, 0.5, 3);
    if (coreTones) objects[1].cmykg = std::array<float, 5>{0.6f, 0.0f, 0.1f, 0.1f, 0.9f};
    VoxelizeSettings s;
    s.voxelSize = glm::dvec3(0.04, 0.08, 0.027);
    TextureSampler textures;
    return voxelize(objects, s, textures);
}

/// volume.vdb as the distance stage writes it, with tone_* grids from the payloads.
void writeVolume(const SurfaceVolume& surface, const std::string& path) {
    SliceStream stream(surface);
    const PayloadTable& p = stream.payloads();
    auto distance = openvdb::FloatGrid::create(0.0f);
    auto object = openvdb::Int32Grid::create(0);
    std::array<openvdb::FloatGrid::Ptr, 5> tone;
    for (auto& g : tone)
        g = openvdb::FloatGrid::create(-1.0f);
    Slice s;
    while (stream.next(s))
        for (int y = 0; y < s.height; ++y)
            for (int x = 0; x < s.width; ++x) {
                const size_t i = size_t(y) * s.width + x;
                if (!s.object[i]) continue;
                const openvdb::Coord q(x, y, s.z);
                distance->tree().setValue(q, s.distance[i]);
                object->tree().setValue(q, s.object[i]);
                for (size_t c = 0; c < 5; ++c)
                    tone[c]->tree().setValue(q, p.tone[s.payload[i]][c]);
            }
    openvdb::GridPtrVec grids{distance, object};
    distance->setName("distance");
    object->setName("object");
    for (size_t c = 0; c < 5; ++c) {
        tone[c]->setName(kToneGridNames[c]);
        grids.push_back(tone[c]);
    }
    for (auto& g : grids)
        g->setTransform(surface.transform);
    openvdb::MetaMap meta;
    meta.insertMeta("metamer:format", openvdb::StringMetadata("volume"));
    const auto& v = surface.voxelSize;
    const auto& o = surface.originMm;
    meta.insertMeta("metamer:voxel_size_mm", openvdb::Vec3DMetadata(openvdb::Vec3d(v.x, v.y, v.z)));
    meta.insertMeta("metamer:origin_mm", openvdb::Vec3DMetadata(openvdb::Vec3d(o.x, o.y, o.z)));
    meta.insertMeta("metamer:dims", openvdb::Vec3IMetadata(openvdb::Vec3i(
                                        surface.dims.x, surface.dims.y, surface.dims.z)));
    openvdb::io::File file(path);
    file.write(grids, meta);
    file.close();
}

std::vector<uint8_t> readMaterials(const std::string& path, int32_t z0, int32_t z1) {
    MaterialSliceReader r(path);
    const size_t n = size_t(r.info().dims.x) * r.info().dims.y;
    std::vector<uint8_t> out(n * size_t(z1 - z0));
    for (int32_t z = z0; z < z1; ++z)
        r.readSlice(z, out.data() + size_t(z - z0) * n);
    return out;
}

TEST(HalftoneCli, SurfaceVolumeThreadsSlicesAndStacksAgree) {
    CliSandbox box;
    const SurfaceVolume surface = toneSurface();
    writeSurfaceVolume(box.path("surface.vdb").string(), surface, "test");
    writeVolume(surface, box.path("volume.vdb").string());
    const int32_t D = surface.dims.z;
    // 1 and 2 threads into the same name (the command line is recorded): the same bytes.
    const auto two =
        box.run({"halftone", "surface.vdb", "-o", "a.vdb", "--threads", "2", "--seed", "3"});
    ASSERT_TRUE(two.exited && two.exitCode == 0) << two.describe();
    const std::string twoBytes = box.read("a.vdb");
    const auto results = box.runAll({
        {"halftone", "surface.vdb", "-o", "a.vdb", "--threads", "1", "--seed", "3"},
        {"halftone", "volume.vdb", "-o", "c.vdb", "--seed", "3"},
        {"halftone", "surface.vdb", "-o", "part.vdb", "--seed", "3", "--slices", "37:50"},
        {"halftone", "surface.vdb", "-o", "stack/", "--seed", "3"},
    });
    for (const auto& r : results)
        ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
    EXPECT_TRUE(box.read("a.vdb") == twoBytes) << "1 and 2 threads differ";
    const auto full = readMaterials(box.path("a.vdb").string(), 0, D);
    EXPECT_EQ(readMaterials(box.path("c.vdb").string(), 0, D), full); // volume = surface path
    EXPECT_EQ(readMaterials(box.path("stack").string(), 0, D), full);
    const size_t n = size_t(surface.dims.x) * surface.dims.y;
    const std::vector<uint8_t> expected(full.begin() + long(37 * n), full.begin() + long(50 * n));
    EXPECT_EQ(readMaterials(box.path("part.vdb").string(), 37, 50), expected);
    size_t counts[7] = {};
    for (uint8_t m : full)
        counts[m]++;
    for (int m = 1; m <= 6; ++m)
        EXPECT_GT(counts[m], 0u) << "material " << m;
    MaterialSliceReader r(box.path("a.vdb").string());
    EXPECT_EQ(r.info().metadata.at("near_depth_mm").get<double>(), 0.5);
    EXPECT_EQ(r.info().metadata.at("seed").get<uint64_t>(), 3u);
}

TEST(HalftoneCli, RefusesBadInputsWithoutOutput) {
    CliSandbox box;
    box.write("junk.vdb", "not a vdb");
    writeSurfaceVolume(box.path("partial.vdb").string(), toneSurface(/*coreTones=*/false), "test");
    const auto results = box.runAll({
        {"halftone", "junk.vdb", "-o", "x.vdb"},
        {"halftone", "partial.vdb", "-o", "y.vdb"},
        {"halftone", "missing.vdb", "-o", "z.vdb"},
        {"halftone", "partial.vdb", "-o", "w.vdb", "--threshold", "1.5"},
    });
    EXPECT_EQ(results[0].exitCode, 1) << results[0].describe();
    EXPECT_TRUE(contains(results[0].err, "junk.vdb")) << results[0].err;
    EXPECT_EQ(results[1].exitCode, 1) << results[1].describe();
    EXPECT_TRUE(contains(results[1].err, "partial.vdb")) << results[1].err;
    EXPECT_TRUE(contains(results[1].err, "metamer separate")) << results[1].err;
    EXPECT_EQ(results[2].exitCode, 1) << results[2].describe();
    EXPECT_TRUE(contains(results[2].err, "missing.vdb")) << results[2].err;
    EXPECT_EQ(results[3].exitCode, 2) << results[3].describe();
    for (const char* out : {"x.vdb", "y.vdb", "z.vdb", "w.vdb"})
        EXPECT_FALSE(box.exists(out)) << out;
    EXPECT_EQ(box.files(), (std::set<std::string>{"junk.vdb", "partial.vdb"}));
}

} // namespace
} // namespace metamer
