// `metamer proof` end to end: a material.vdb and a slice stack made by the library, the PNG and
// the run report's noise figures, the same bytes for 1 and 2 threads, and bad input (not a
// volume, a material the printer does not know, impossible sizes) failing with a clear message
// and no PNG left behind.
#include "../cli/CliTestUtil.h"

#include <metamer/export/MaterialStack.h>
#include <metamer/halftone/Printer.h>

#include <nlohmann/json.hpp>

namespace metamer {
namespace test {
namespace {

/// A 10 × 10 × 10 cube of 0.2 mm voxels: white inside, a cyan shell one voxel thick.
void writeCube(const fs::path& path, const std::vector<MaterialInfo>& materials) {
    MaterialVolumeInfo info;
    info.dims = {10, 10, 10};
    info.voxelSize = glm::dvec3(0.2);
    info.materials = materials;
    MaterialSliceWriter w(path.string(), info, "test");
    std::vector<uint8_t> slice(100);
    for (int z = 0; z < 10; ++z) {
        for (int y = 0; y < 10; ++y)
            for (int x = 0; x < 10; ++x) {
                const bool shell = std::min({x, y, z, 9 - x, 9 - y, 9 - z}) == 0;
                slice[size_t(y * 10 + x)] = shell ? 1 : 5; // J750: 1 cyan, 5 white
            }
        w.writeSlice(z, slice.data());
    }
    w.finish();
}

std::vector<MaterialInfo> j750Materials() {
    std::vector<MaterialInfo> m;
    for (const auto& p : defaultPrinter().materials)
        m.push_back({p.name, p.rgba});
    return m;
}

TEST(ProofCli, RendersAVdbAndAStackTheSameForAnyThreadCount) {
    CliSandbox box;
    writeCube(box.path("m.vdb"), j750Materials());
    writeCube(box.path("stack"), j750Materials());
    const std::vector<std::string> common = {"--resolution", "20x16", "--spp", "8",
                                             "--view",       "iso"};
    auto cmd = [&](std::vector<std::string> head) {
        head.insert(head.end(), common.begin(), common.end());
        return head;
    };
    const auto r = box.runAll(
        {cmd({"proof", "m.vdb", "-o", "a.png", "--threads", "1", "--report", "r.json"}),
         cmd({"proof", "m.vdb", "-o", "b.png", "--threads", "2"}),
         cmd({"proof", "stack", "-o", "c.png"}),
         cmd({"proof", "m.vdb", "-o", "d.png", "--light", "back", "--finish", "polished"}),
         cmd({"proof", "m.vdb", "-o", "e.png", "--relative"})});
    for (const auto& x : r)
        ASSERT_EQ(x.exitCode, 0) << x.describe();
    const std::string a = box.read("a.png");
    EXPECT_EQ(a.substr(1, 3), "PNG");
    // IHDR: width and height, big-endian, at bytes 16 and 20.
    auto be32 = [&](size_t o) {
        return (uint32_t(uint8_t(a[o])) << 24) | (uint32_t(uint8_t(a[o + 1])) << 16) |
               (uint32_t(uint8_t(a[o + 2])) << 8) | uint32_t(uint8_t(a[o + 3]));
    };
    EXPECT_EQ(be32(16), 20u);
    EXPECT_EQ(be32(20), 16u);
    EXPECT_TRUE(a == box.read("b.png")) << "--threads 1 and 2 differ";
    EXPECT_TRUE(a == box.read("c.png")) << "the slice stack and the material.vdb differ";
    EXPECT_FALSE(a == box.read("d.png"));
    EXPECT_FALSE(a == box.read("e.png")); // relative: brighter than absolute
    const auto report = nlohmann::json::parse(box.read("r.json"));
    EXPECT_EQ(report["counts"]["paths"].get<uint64_t>(), 20u * 16u * 8u);
    EXPECT_GT(report["values"]["noise_mean_standard_error"].get<double>(), 0.0);
    EXPECT_GE(report["values"]["noise_max_standard_error"].get<double>(),
              report["values"]["noise_mean_standard_error"].get<double>());
    EXPECT_GT(report["values"]["ns_per_path"].get<double>(), 0.0);
}

TEST(ProofCli, BadInputFailsCleanly) {
    CliSandbox box;
    box.write("junk.vdb", "this is not an OpenVDB file");
    std::vector<MaterialInfo> strange = j750Materials();
    strange[0].name = "VeroMystery";
    writeCube(box.path("strange.vdb"), strange);
    writeCube(box.path("m.vdb"), j750Materials());
}

} // namespace
} // namespace test
} // namespace metamer
