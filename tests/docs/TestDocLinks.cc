// The documentation's cross-references resolve: every relative Markdown link in README.md and
// docs/*.md names an existing file (and, with #anchor, a heading of it), every docs/NAME.md a
// source file mentions exists, and every docs/design.md §"Heading" citation names a heading of
// docs/design.md. A renamed page or heading fails here instead of leaving a dead reference.
#include <gtest/gtest.h>

#include <cctype>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

const fs::path kRoot = METAMER_SOURCE_DIR;

std::string readFile(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/// The lines of a Markdown file outside fenced code blocks, so that a `# comment` in a shell
/// example is no heading; with blankCode, inline code spans are blanked too, so that a link
/// written as code is not followed (headings keep theirs: GitHub's anchor includes the text).
std::vector<std::string> proseLines(const std::string& text, bool blankCode) {
    std::vector<std::string> lines;
    std::istringstream in(text);
    std::string line;
    bool fenced = false;
    while (std::getline(in, line)) {
        if (line.rfind("```", 0) == 0) {
            fenced = !fenced;
            continue;
        }
        if (fenced) continue;
        bool code = false;
        for (char& c : line) {
            if (!blankCode) break;
            if (c == '`')
                code = !code;
            else if (code)
                c = ' ';
        }
        lines.push_back(line);
    }
    return lines;
}

/// Decodes one UTF-8 code point at s[i], advancing i (a stray byte is returned as itself).
char32_t nextCodePoint(const std::string& s, size_t& i) {
    const unsigned char c = static_cast<unsigned char>(s[i++]);
    const int extra = c >= 0xF0 ? 3 : c >= 0xE0 ? 2 : c >= 0xC0 ? 1 : 0;
    char32_t cp = extra == 3 ? c & 0x07 : extra == 2 ? c & 0x0F : extra == 1 ? c & 0x1F : c;
    for (int k = 0; k < extra && i < s.size(); ++k)
        cp = (cp << 6) | (s[i++] & 0x3F);
    return cp;
}

/// GitHub's anchor of a heading: lower case, spaces to '-', and everything but letters, digits,
/// '-' and '_' dropped. Letters outside ASCII are those of Latin-1, Latin Extended and Greek
/// (what these docs use: é, µ, α, γ); other symbols (→, ×, —, §) are dropped as GitHub does.
std::string anchorOf(const std::string& heading) {
    std::string out;
    size_t i = 0;
    while (i < heading.size()) {
        const size_t start = i;
        const char32_t cp = nextCodePoint(heading, i);
        if (cp < 0x80) {
            const char c = char(cp);
            if (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_')
                out += char(std::tolower(static_cast<unsigned char>(c)));
            else if (c == ' ')
                out += '-';
            continue;
        }
        const bool latin = (cp >= 0xC0 && cp <= 0x24F && cp != 0xD7 && cp != 0xF7) || cp == 0xB5;
        const bool greek = cp >= 0x370 && cp <= 0x3FF;
        if (!latin && !greek) continue;
        if (cp >= 0x391 && cp <= 0x3A9) { // capital Greek → small (what GitHub's lower case does)
            const char32_t small = cp + 0x20;
            out += char(0xC0 | (small >> 6));
            out += char(0x80 | (small & 0x3F));
        } else {
            out += heading.substr(start, i - start);
        }
    }
    return out;
}

/// The anchors of a Markdown file's headings (repeats get -1, -2, … as on GitHub).
std::set<std::string> anchorsOf(const fs::path& page) {
    std::set<std::string> anchors;
    for (const std::string& line : proseLines(readFile(page), false)) {
        const size_t hashes = line.find_first_not_of('#');
        if (hashes == 0 || hashes == std::string::npos || hashes > 6 || line[hashes] != ' ')
            continue;
        std::string text = line.substr(hashes + 1);
        // Link text stands for the link in a heading.
        text = std::regex_replace(text, std::regex(R"(\[([^\]]*)\]\([^)]*\))"), "$1");
        const std::string base = anchorOf(text);
        std::string anchor = base;
        for (int n = 1; anchors.count(anchor); ++n)
            anchor = base + "-" + std::to_string(n);
        anchors.insert(anchor);
    }
    return anchors;
}

std::vector<fs::path> markdownPages() {
    std::vector<fs::path> pages = {kRoot / "README.md"};
    for (const auto& entry : fs::directory_iterator(kRoot / "docs"))
        if (entry.path().extension() == ".md") pages.push_back(entry.path());
    return pages;
}

/// Source files that may mention docs pages: the library, plugins, tools, tests, benchmarks
/// and scripts (not this file, whose comments show the patterns).
std::vector<fs::path> sourceFiles() {
    std::vector<fs::path> files;
    for (const char* dir : {"pipeline", "plugins", "vdbtools", "tests", "bench", "scripts"}) {
        for (const auto& entry : fs::recursive_directory_iterator(kRoot / dir)) {
            if (!entry.is_regular_file() || entry.path().filename() == "TestDocLinks.cc") continue;
            const std::string ext = entry.path().extension().string();
            if (ext == ".cc" || ext == ".h" || ext == ".py" || ext == ".sh" || ext == ".txt" ||
                ext == ".md")
                files.push_back(entry.path());
        }
    }
    return files;
}

} // namespace

TEST(DocLinks, AnchorsFollowGitHubsRule) {
    EXPECT_EQ(anchorOf("metamer voxelize — meshes to surface.vdb"),
              "metamer-voxelize--meshes-to-surfacevdb");
    EXPECT_EQ(anchorOf("The lookup table (`DeviceModel`, `Separation`, `Profile.h`)"),
              "the-lookup-table-devicemodel-separation-profileh");
    EXPECT_EQ(anchorOf("White → clear"), "white--clear");
    EXPECT_EQ(anchorOf("Translucency α"), "translucency-α");
    EXPECT_EQ(anchorOf("What it gives (j750-synthetic, d_near = 0.5 mm)"),
              "what-it-gives-j750-synthetic-d_near--05-mm");
}

TEST(DocLinks, EveryRelativeLinkNamesAnExistingFileAndHeading) {
    const std::regex link(R"(\]\(([^)\s]+)\))");
    int checked = 0;
    for (const fs::path& page : markdownPages()) {
        for (const std::string& line : proseLines(readFile(page), true)) {
            for (std::sregex_iterator m(line.begin(), line.end(), link), end; m != end; ++m) {
                const std::string target = (*m)[1];
                if (target.find("://") != std::string::npos || target.rfind("mailto:", 0) == 0)
                    continue;
                const size_t hash = target.find('#');
                const std::string file = target.substr(0, hash);
                const fs::path resolved = file.empty() ? page : page.parent_path() / file;
                ++checked;
                ASSERT_TRUE(fs::exists(resolved)) << page.filename() << ": link to " << target
                                                  << ": " << resolved << " does not exist";
                if (hash == std::string::npos) continue;
                const std::string anchor = target.substr(hash + 1);
                EXPECT_TRUE(anchorsOf(resolved).count(anchor))
                    << page.filename() << ": link to " << target << ": " << resolved.filename()
                    << " has no heading with the anchor #" << anchor;
            }
        }
    }
    EXPECT_GT(checked, 50); // the docs link to each other; a parser that finds none is broken
}

TEST(DocLinks, EveryDocsPageTheSourcesMentionExists) {
    const std::regex mention(R"(docs/([A-Za-z0-9_-]+\.md))");
    int checked = 0;
    for (const fs::path& file : sourceFiles()) {
        const std::string text = readFile(file);
        for (std::sregex_iterator m(text.begin(), text.end(), mention), end; m != end; ++m) {
            ++checked;
            EXPECT_TRUE(fs::exists(kRoot / "docs" / std::string((*m)[1])))
                << fs::relative(file, kRoot) << " mentions docs/" << (*m)[1]
                << ", which does not exist";
        }
    }
    EXPECT_GT(checked, 20);
}

TEST(DocLinks, EveryDesignCitationNamesAHeadingOfTheDesignPage) {
    std::set<std::string> headings;
    for (const std::string& line : proseLines(readFile(kRoot / "docs" / "design.md"), false)) {
        const size_t hashes = line.find_first_not_of('#');
        if (hashes > 0 && hashes != std::string::npos && line[hashes] == ' ') {
            EXPECT_TRUE(headings.insert(line.substr(hashes + 1)).second)
                << "docs/design.md has two headings \"" << line.substr(hashes + 1)
                << "\": citations would be ambiguous";
        }
    }
    // docs/design.md §"Heading", the heading possibly on the comment's next line.
    const std::regex citation("docs/design\\.md\\s*(?:(?://+|#)\\s*)?§\"([^\"]+)\"");
    int checked = 0;
    std::vector<fs::path> files = sourceFiles();
    for (const fs::path& page : markdownPages())
        files.push_back(page);
    for (const fs::path& file : files) {
        const std::string text = readFile(file);
        for (std::sregex_iterator m(text.begin(), text.end(), citation), end; m != end; ++m) {
            ++checked;
            EXPECT_TRUE(headings.count((*m)[1]))
                << fs::relative(file, kRoot) << " cites docs/design.md §\"" << (*m)[1]
                << "\", which is not a heading there";
        }
    }
    EXPECT_GT(checked, 20);
}
