// Raw tonal values from the scene key "cmykg": voxelize writes them on exactly the surface
// voxels of the objects that give them (oracle: the surface and object grids), marks the rest
// kNoTone for `metamer separate`, and the halftoner refuses those.
#include "../voxelize/VoxelizeTestUtil.h"

#include <metamer/core/Error.h>
#include <metamer/halftone/LayeredHalftoner.h>
#include <metamer/io/TextureSampler.h>
#include <metamer/slab/SliceStream.h>
#include <metamer/voxelize/Voxelize.h>

#include <gtest/gtest.h>

#include <cstdio>

namespace metamer {
namespace {

VoxelizeObject makeObject(const std::string& name, MeshPart mesh) {
    VoxelizeObject o;
    o.name = o.source = name;
    o.mesh = std::move(mesh);
    return o;
}

SurfaceVolume voxelizeShellAndCore(bool shellTones) {
    std::vector<VoxelizeObject> objects = {
        makeObject("shell", test::makeBox({0, 0, 0}, {1, 1, 1})),
        makeObject("core", test::makeSphere({0.5, 0.5, 0.5}, 0.3, 3))};
    objects[1].cmykg = std::array<float, 5>{0.1f, 0.2f, 0.3f, 0.4f, 0.5f};
    if (shellTones) objects[0].cmykg = std::array<float, 5>{0.9f, 0.0f, 0.05f, 0.0f, 1.0f};
    VoxelizeSettings s;
    s.voxelSize = glm::dvec3(0.03, 0.04, 0.025);
    TextureSampler textures;
    return voxelize(objects, s, textures);
}

TEST(RawTones, WrittenOnExactlyTheSurfaceVoxelsOfObjectsThatGiveThem) {
    const SurfaceVolume v = voxelizeShellAndCore(/*shellTones=*/false);
    ASSERT_TRUE(v.hasTone());
    for (size_t c = 0; c < 5; ++c) {
        EXPECT_EQ(v.tone[c]->getName(), kToneGridNames[c]);
        EXPECT_EQ(v.tone[c]->background(), kNoTone);
    }
    const float core[5] = {0.1f, 0.2f, 0.3f, 0.4f, 0.5f};
    uint64_t coreSurface = 0, shellSurface = 0;
    for (auto it = v.surface->cbeginValueOn(); it; ++it) {
        const openvdb::Coord q = it.getCoord();
        const int32_t owner = v.object->tree().getValue(q);
        for (size_t c = 0; c < 5; ++c) {
            ASSERT_EQ(v.tone[c]->tree().isValueOn(q), owner == 2) << q;
            ASSERT_EQ(v.tone[c]->tree().getValue(q), owner == 2 ? core[c] : kNoTone) << q;
        }
        (owner == 2 ? coreSurface : shellSurface)++;
    }
    EXPECT_GT(coreSurface, 100u);
    EXPECT_GT(shellSurface, 100u);
    for (size_t c = 0; c < 5; ++c)
        EXPECT_EQ(uint64_t(v.tone[c]->activeVoxelCount()), coreSurface);
}

TEST(RawTones, NoToneGridsWithoutCmykgAndAllActiveWhenEveryObjectHasThem) {
    std::vector<VoxelizeObject> objects = {
        makeObject("box", test::makeBox({0, 0, 0}, {0.5, 0.4, 0.3}))};
    VoxelizeSettings s;
    s.voxelSize = glm::dvec3(0.03, 0.04, 0.025);
    TextureSampler textures;
    EXPECT_FALSE(voxelize(objects, s, textures).hasTone());

    const SurfaceVolume all = voxelizeShellAndCore(/*shellTones=*/true);
    ASSERT_TRUE(all.hasTone());
    EXPECT_EQ(all.tone[0]->activeVoxelCount(), all.surface->activeVoxelCount());
}

TEST(RawTones, SurviveTheFileAndReachTheSliceStreamsPayloads) {
    const SurfaceVolume v = voxelizeShellAndCore(/*shellTones=*/false);
    const std::string path = ::testing::TempDir() + "raw_tones_surface.vdb";
    writeSurfaceVolume(path, v, "test");
    const SurfaceVolume r = readSurfaceVolume(path);
    std::remove(path.c_str());
    ASSERT_TRUE(r.hasTone());
    EXPECT_EQ(r.tone[4]->background(), kNoTone);
    SliceStream stream(r);
    const PayloadTable& p = stream.payloads();
    ASSERT_EQ(p.tone.size(), p.size());
    for (size_t k = 0; k < p.size(); ++k) {
        const float expected = p.object[k] == 2 ? 0.4f : kNoTone;
        ASSERT_EQ(p.tone[k][3], expected) << k;
    }
    // The halftoner refuses surface voxels that separate has not filled.
    LayeredHalftoner ht(HalftoneOptions{}, defaultPrinter(), r.dims, r.voxelSize);
    Slice a, b;
    ASSERT_TRUE(stream.next(a));
    ASSERT_TRUE(stream.next(b));
    std::vector<uint8_t> out(size_t(r.dims.x) * r.dims.y);
    const HalftoneSlice ha = HalftoneSlice::fromStream(a, p.tone),
                        hb = HalftoneSlice::fromStream(b, p.tone);
    EXPECT_THROW(ht.process(ha, &hb, out.data()), InputError);
}

} // namespace
} // namespace metamer
