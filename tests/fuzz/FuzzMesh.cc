// libFuzzer harness: one mesh format through readMesh (the registered reader plugin, then
// validateMesh), the format given by METAMER_FUZZ_EXTENSION at compile time.
//  - OBJ: the input up to a line "@@mtl" is input.obj, the rest input.mtl (so `mtllib
//    input.mtl` in the OBJ reaches the fuzzed MTL); a 2 × 2 texture tex.ppm lies beside it.
//  - glTF: an input starting with the GLB magic "glTF" is read as input.glb, else input.gltf.
// A refusal (InputError, UsageError) is an answer; a crash, a sanitizer report, a leak, a hang
// or running out of memory is a finding.
#include "FuzzCommon.h"

#include <metamer/core/Error.h>
#include <metamer/io/MeshReader.h>

#include <cstring>
#include <string_view>

#ifndef METAMER_FUZZ_EXTENSION
#error "METAMER_FUZZ_EXTENSION must name the format, e.g. \".obj\""
#endif

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace metamer;
    static const bool init = [] {
        const char ppm[] = "P6\n2 2\n255\n\xff\x00\x00\x00\xff\x00\x00\x00\xff\xff\xff\xff";
        fuzz::writeFile("tex.ppm", reinterpret_cast<const uint8_t*>(ppm), sizeof ppm - 1);
        return true;
    }();
    (void)init;
    std::string_view in(reinterpret_cast<const char*>(data), size);
    std::string ext = METAMER_FUZZ_EXTENSION;
    if (ext == ".gltf" && in.substr(0, 4) == "glTF") ext = ".glb";
    if (ext == ".obj") {
        const size_t cut = in.find("\n@@mtl\n");
        const std::string_view mtl = cut == in.npos ? std::string_view() : in.substr(cut + 7);
        if (cut != in.npos) in = in.substr(0, cut);
        fuzz::writeFile("input.mtl", reinterpret_cast<const uint8_t*>(mtl.data()), mtl.size());
    }
    const std::string path =
        fuzz::writeInput(reinterpret_cast<const uint8_t*>(in.data()), in.size(), ext.c_str());
    // A texture that cannot be read is replaced by a colour, so that reading goes on past it.
    MeshReadOptions options;
    options.missingTextureColor = glm::vec4(0.5f, 0.5f, 0.5f, 1.0f);
    try {
        const std::vector<MeshPart> parts = readMesh(path, options);
        (void)parts;
    } catch (const InputError&) {
    } catch (const UsageError&) {
    }
    return 0;
}
