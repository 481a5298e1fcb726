// The committed manual pages (docs/man/) are exactly what the tools generate from their option
// tables: a changed option without scripts/update-man.sh fails here.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

namespace {

std::string run(const std::string& command) {
    std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
    std::string out;
    std::array<char, 4096> buf{};
    size_t n;
    while ((n = fread(buf.data(), 1, buf.size(), pipe.get())) > 0)
        out.append(buf.data(), n);
    return out;
}

} // namespace

TEST(ManPages, EveryToolHasACurrentManualPage) {
    const std::string overview = run(std::string(METAMER_BINARY) + " help");
    std::istringstream lines(overview.substr(overview.find("Tools:")));
    std::string line;
    std::getline(lines, line);
    int tools = 0;
    while (std::getline(lines, line)) {
        std::istringstream words(line);
        std::string tool;
        if (!(words >> tool)) continue;
        ++tools;
        const std::string page =
            std::string(METAMER_SOURCE_DIR) + "/docs/man/metamer-" + tool + ".1";
        ASSERT_TRUE(std::filesystem::exists(page))
            << page << " is missing: run scripts/update-man.sh";
        std::ifstream in(page);
        const std::string committed((std::istreambuf_iterator<char>(in)),
                                    std::istreambuf_iterator<char>());
        EXPECT_EQ(committed, run(std::string(METAMER_BINARY) + " help --man " + tool))
            << page << " is stale: run scripts/update-man.sh";
    }
    EXPECT_GE(tools, 2);
}
