// The job identity hash: a function of file contents and settings, not of paths or the order
// options were given in; any changed byte or value changes it.
#include <metamer/core/Error.h>
#include <metamer/print/JobIdentity.h>

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace {

namespace fs = std::filesystem;
using metamer::jobIdentity;

class JobIdentityTest : public ::testing::Test {
protected:
    void SetUp() override {
        std::string tmpl = (fs::temp_directory_path() / "metamer-identity-XXXXXX").string();
        ASSERT_TRUE(::mkdtemp(tmpl.data()));
        dir = tmpl;
    }
    void TearDown() override { fs::remove_all(dir); }
    std::string write(const std::string& name, const std::string& bytes) const {
        const fs::path p = dir / name;
        fs::create_directories(p.parent_path());
        std::ofstream(p, std::ios::binary) << bytes;
        return p.string();
    }
    fs::path dir;
};

TEST_F(JobIdentityTest, DependsOnContentAndSettingsNotOnPathsOrOrder) {
    const std::string a = write("a.obj", "v 0 0 0\n"), b = write("b.png", "PNG bytes");
    const std::string a2 = write("elsewhere/other-name.obj", "v 0 0 0\n");
    const std::string id = jobIdentity({a, b}, {{"size", "3"}, {"seed", "7"}});
    EXPECT_EQ(id.size(), 64u);
    EXPECT_EQ(id.find_first_not_of("0123456789abcdef"), std::string::npos) << id;
    // Another path to the same bytes, options in another order: the same job.
    EXPECT_EQ(jobIdentity({a2, b}, {{"seed", "7"}, {"size", "3"}}), id);
    // A value, an option, a byte, the files' order or a split between files: another job.
    EXPECT_NE(jobIdentity({a, b}, {{"size", "3"}, {"seed", "8"}}), id);
    EXPECT_NE(jobIdentity({a, b}, {{"size", "3"}}), id);
    EXPECT_NE(jobIdentity({a, b}, {{"size", "3"}, {"seed", "7"}, {"layer", "14"}}), id);
    EXPECT_NE(jobIdentity({b, a}, {{"size", "3"}, {"seed", "7"}}), id);
    const std::string c = write("c.obj", "v 0 0 1\n");
    EXPECT_NE(jobIdentity({c, b}, {{"size", "3"}, {"seed", "7"}}), id);
    const std::string left = write("l", "v 0 0 0\nPNG"), right = write("r", " bytes");
    EXPECT_NE(jobIdentity({left, right}, {{"size", "3"}, {"seed", "7"}}), id);
    // Where a name ends and its value starts counts too.
    EXPECT_NE(jobIdentity({}, {{"seed", "7"}}), jobIdentity({}, {{"seed7", ""}}));
}

TEST_F(JobIdentityTest, AMissingFileIsAnInputErrorNamingIt) {
    try {
        jobIdentity({(dir / "gone.obj").string()}, {});
        FAIL() << "no error";
    } catch (const metamer::InputError& e) {
        EXPECT_NE(std::string(e.what()).find("gone.obj"), std::string::npos) << e.what();
    }
}

} // namespace
