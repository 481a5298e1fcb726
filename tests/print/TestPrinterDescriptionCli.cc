// `metamer print --printer printers/j5.json`: the J5's description alone gives a 300 × 300 dpi
// job of 18.75 µm layers on its own voxel.
// (export/GcvfWriter.h gcvfOptionsFor; tests/export/TestPrinterJobs.cc checks it through
// print()).
#include "../cli/CliTestUtil.h"
#include "../export/ConfigXml.h"

#include <gtest/gtest.h>

#include <regex>

namespace {

using namespace metamer::test;

TEST(PrinterDescriptionCli, J5DescriptionGivesItsResolutionAndLayers) {
    CliSandbox box;
    // 2.54 × 1.27 × 0.75 mm: 30 × 15 pixels at 300 dpi, 40 layers of 18.75 µm.
    box.write("box.obj", objText(boxMesh({0, 0, 0}, {2.54, 1.27, 0.75})));
    const std::string j5 = std::string(METAMER_SOURCE_DIR) + "/printers/j5.json";
    const CliResult r = box.run({"print", "box.obj", "--printer", j5, "-o", "job/"}, 120);
    ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
    const std::string xml = box.read("job/ConfigFile.xml");
    EXPECT_EQ(configGeometry(xml), j5BoxGeometry());
    // The J5 has one layer mode; the J750's are refused with the J5's named.
    const CliResult bad =
        box.run({"print", "box.obj", "--printer", j5, "--layer", "27", "-o", "bad/"});
    EXPECT_TRUE(bad.exited && bad.exitCode == 2) << bad.describe();
    EXPECT_NE(bad.err.find("18.75"), std::string::npos) << bad.describe();
    EXPECT_FALSE(box.exists("bad"));
}

} // namespace
