// The job identity hash: SHA-256 from Debian's nettle (a well-kept implementation; none of
// the other dependencies offers a cryptographic hash).
#include <metamer/core/Error.h>
#include <metamer/core/Version.h>
#include <metamer/print/JobIdentity.h>

#include <nettle/sha2.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace metamer {

std::string jobIdentity(const std::vector<std::string>& files,
                        std::vector<std::pair<std::string, std::string>> settings) {
    sha256_ctx ctx;
    sha256_init(&ctx);
    auto add = [&](const std::string& s) {
        sha256_update(&ctx, s.size(), reinterpret_cast<const uint8_t*>(s.data()));
    };
    // Lengths before contents, so that no two different inputs run into the same bytes.
    auto field = [&](const std::string& s) {
        add(std::to_string(s.size()) + ":");
        add(s);
    };
    field("metamer job identity 1");
    field(kVersion);
    std::stable_sort(settings.begin(), settings.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    add("settings " + std::to_string(settings.size()) + "\n");
    for (const auto& [name, value] : settings) {
        field(name);
        field(value);
    }
    add("files " + std::to_string(files.size()) + "\n");
    std::vector<char> buffer(size_t(1) << 20);
    for (const std::string& path : files) {
        std::ifstream in(path, std::ios::binary | std::ios::ate);
        if (!in) throw InputError("cannot read " + path + " (hashing the job's inputs)");
        add(std::to_string(uint64_t(in.tellg())) + ":");
        in.seekg(0);
        while (in) {
            in.read(buffer.data(), std::streamsize(buffer.size()));
            sha256_update(&ctx, size_t(in.gcount()),
                          reinterpret_cast<const uint8_t*>(buffer.data()));
        }
        if (in.bad()) throw InputError("cannot read " + path + " (hashing the job's inputs)");
    }
    uint8_t digest[SHA256_DIGEST_SIZE];
    sha256_digest(&ctx, SHA256_DIGEST_SIZE, digest);
    static const char* kHex = "0123456789abcdef";
    std::string hex;
    for (uint8_t b : digest) {
        hex += kHex[b >> 4];
        hex += kHex[b & 15];
    }
    return hex;
}

std::vector<std::string> jobInputFiles(const Scene& scene, const LoadedScene& loaded) {
    namespace fs = std::filesystem;
    std::vector<std::string> files;
    auto add = [&](const std::string& path) {
        if (!path.empty() && std::find(files.begin(), files.end(), path) == files.end())
            files.push_back(path);
    };
    add(scene.path);
    for (const std::string& mesh : loaded.inputs) {
        add(mesh);
        // Material libraries change the colours but are not meshes of their own.
        std::string ext = fs::path(mesh).extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(),
                       [](unsigned char c) { return char(std::tolower(c)); });
        if (ext != ".obj") continue;
        std::ifstream in(mesh);
        std::string line;
        while (std::getline(in, line)) {
            std::istringstream words(line);
            std::string keyword, name;
            if (!(words >> keyword) || keyword != "mtllib") continue;
            std::getline(words >> std::ws, name);
            while (!name.empty() && (name.back() == '\r' || name.back() == ' '))
                name.pop_back();
            const fs::path library = fs::path(mesh).parent_path() / name;
            if (fs::is_regular_file(library)) add(library.string());
        }
    }
    for (const VoxelizeObject& o : loaded.objects)
        for (const TextureRef& t : o.mesh.textures)
            if (fs::is_regular_file(t.path)) add(t.path);
    return files;
}

} // namespace metamer
