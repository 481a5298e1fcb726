// `metamer export` end to end: the real binary on material stacks and material.vdb files made
// by the library, exit codes, messages, no leftovers on failure, same bytes for 1 and 2 threads.
#include "../cli/CliTestUtil.h"
#include "ExportTestUtil.h"

#include <metamer/export/GcvfWriter.h>

namespace metamer {
namespace test {
namespace {

void writeInput(const DenseMaterials& d, const fs::path& path) {
    MaterialSliceWriter w(path.string(), d.info, "test");
    for (int32_t z = 0; z < d.info.dims.z; ++z)
        w.writeSlice(z, d.slice(z));
    w.finish();
}

TEST(ExportCli, GcvfFromStackAndVdbAreEqualAndThreadIndependent) {
    CliSandbox box;
    const DenseMaterials d = randomMaterials({40, 22, 33}, {0.0423, 0.0847, 0.027}, 21);
    writeInput(d, box.path("stack"));
    writeInput(d, box.path("m.vdb"));
    // The same command (the manifest records it) with 1 and then 2 threads.
    const auto one = box.run({"export", "stack", "-o", "a.gcvf", "--threads", "1"});
    ASSERT_EQ(one.exitCode, 0) << one.describe();
    fs::rename(box.path("a.gcvf"), box.path("one.gcvf"));
    const auto r = box.runAll({{"export", "stack", "-o", "a.gcvf", "--threads", "2"},
                               {"export", "m.vdb", "--format", "gcvf", "-o", "c.gcvf"},
                               {"export", "m.vdb", "-o", "layers/", "--layer", "14"}});
    for (const auto& x : r)
        ASSERT_EQ(x.exitCode, 0) << x.describe();
    EXPECT_TRUE(box.read("a.gcvf") == box.read("one.gcvf")) << "--threads 1 and 2 differ";
    // The manifests differ only in the recorded command line; the layers are identical.
    const auto a = readZip(box.path("a.gcvf")), c = readZip(box.path("c.gcvf"));
    ASSERT_EQ(a.size(), c.size());
    for (size_t i = 0; i + 1 < a.size(); ++i)
        EXPECT_TRUE(a[i].bytes == c[i].bytes) << a[i].name;
    EXPECT_TRUE(box.exists("layers/slice_0.png"));
    EXPECT_TRUE(box.exists("layers/ConfigFile.xml"));
    EXPECT_TRUE(contains(one.err, "export: 33 layers of 40 x 22 pixels (gcvf)")) << one.err;
}

TEST(ExportCli, BadInputFailsWithTheFileNamedAndLeavesNothing) {
    CliSandbox box;
    const DenseMaterials d = randomMaterials({12, 10, 5}, {0.0423, 0.0847, 0.027}, 22);
    writeInput(d, box.path("stack"));
    fs::remove(box.path("stack/slice_000003.png"));
    const auto before = box.files();
    const auto r = box.run({"export", "stack", "-o", "job.gcvf"});
    EXPECT_EQ(r.exitCode, 1) << r.describe();
    EXPECT_TRUE(contains(r.err, "slice_000003.png is missing")) << r.err;
    EXPECT_EQ(joinNames(newFiles(before, box.files())), "(none)");

    const auto u = box.runAll({{"export", "stack", "-o", "job.gcvf", "--format", "zip"},
                               {"export", "stack", "-o", "job.gcvf", "--layer", "-3"},
                               {"export", "stack", "-o", "job.gcvf", "--background", "1,2,3"},
                               {"export", "nothing", "-o", "job.gcvf"},
                               {"export", "stack", "-o", "no/such/dir/job.gcvf"}});
    EXPECT_EQ(u[0].exitCode, 2) << u[0].describe();
    EXPECT_EQ(u[1].exitCode, 2) << u[1].describe();
    EXPECT_EQ(u[2].exitCode, 2) << u[2].describe();
    EXPECT_EQ(u[3].exitCode, 1) << u[3].describe();
    EXPECT_TRUE(contains(u[3].err, "nothing does not exist")) << u[3].err;
    EXPECT_EQ(u[4].exitCode, 1) << u[4].describe();
    EXPECT_EQ(joinNames(newFiles(before, box.files())), "(none)");
}

} // namespace
} // namespace test
} // namespace metamer
