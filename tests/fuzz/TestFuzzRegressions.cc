// The inputs the fuzzers found (tests/fuzz/regressions/NAME/), read by the ordinary (Release)
// build's readers: each must be refused with an InputError that names the file, except those
// named "accepted-…" (valid files that crashed a reader), which must read. (VDB inputs:
// VdbFile.FuzzRegressionsAreRefused.) The fuzz harnesses replay the same files under the
// sanitizers (scripts/fuzz.sh).
#include <metamer/color/Profile.h>
#include <metamer/core/Error.h>
#include <metamer/halftone/HalftoneInput.h>
#include <metamer/halftone/Printer.h>
#include <metamer/io/Cgats.h>
#include <metamer/io/MeshReader.h>
#include <metamer/io/Scene.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

namespace metamer {
namespace {

namespace fs = std::filesystem;

std::string readBytes(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

void writeBytes(const fs::path& p, const std::string& bytes) {
    std::ofstream out(p, std::ios::binary);
    out << bytes;
}

/// Reads path with the reader of one harness.
using Reader = std::function<void(const std::string& path)>;

void readAsMesh(const std::string& path) {
    MeshReadOptions o;
    o.missingTextureColor = glm::vec4(0.5f);
    (void)readMesh(path, o);
}

const std::map<std::string, Reader>& readers() {
    static const std::map<std::string, Reader> r = {
        {"cgats", [](const std::string& p) { (void)readCgats(p); }},
        {"obj", readAsMesh},
        {"ply", readAsMesh},
        {"off", readAsMesh},
        {"stl", readAsMesh},
        {"gltf", readAsMesh},
        {"wrl", readAsMesh},
        {"3mf", readAsMesh},
        {"scene", [](const std::string& p) { (void)readScene(p); }},
        {"printer", [](const std::string& p) { (void)readPrinter(p); }},
        {"icc", [](const std::string& p) { (void)readDeviceLink(p); }},
        // A slice-stack manifest: the file as the manifest.json of a folder named after it.
        {"stack",
         [](const std::string& p) {
             const fs::path folder = p + ".stack";
             fs::create_directories(folder);
             fs::copy_file(p, folder / "manifest.json", fs::copy_options::overwrite_existing);
             HalftoneInput in(folder.string(), 0, INT32_MAX);
         }},
    };
    return r;
}

TEST(FuzzRegressions, EachIsRefusedWithTheFileNamed) {
    const fs::path root = fs::path(METAMER_SOURCE_DIR) / "tests/fuzz/regressions";
    const fs::path work =
        fs::temp_directory_path() / ("metamer-fuzz-regressions-" + std::to_string(::getpid()));
    fs::create_directories(work);
    int n = 0;
    for (const auto& [name, read] : readers()) {
        if (!fs::is_directory(root / name)) continue;
        for (const auto& e : fs::directory_iterator(root / name)) {
            SCOPED_TRACE(e.path().string());
            // The harnesses' split: an OBJ input up to a line "@@mtl" is the OBJ, the rest
            // input.mtl beside it.
            std::string bytes = readBytes(e.path());
            fs::path path = work / e.path().filename();
            if (name == "obj") {
                const size_t cut = bytes.find("\n@@mtl\n");
                writeBytes(work / "input.mtl",
                           cut == std::string::npos ? "" : bytes.substr(cut + 7));
                if (cut != std::string::npos) bytes.resize(cut);
            }
            writeBytes(path, bytes);
            // "accepted-…": a valid file that crashed the reader; it must now simply read.
            if (e.path().filename().string().rfind("accepted-", 0) == 0) {
                EXPECT_NO_THROW(read(path.string()));
                ++n;
                continue;
            }
            try {
                read(path.string());
                ADD_FAILURE() << "read without an error";
            } catch (const InputError& err) {
                EXPECT_NE(std::string(err.what()).find(path.filename().string()), std::string::npos)
                    << err.what();
            }
            ++n;
        }
    }
    fs::remove_all(work);
    std::cerr << n << " regression inputs\n";
}

} // namespace
} // namespace metamer
