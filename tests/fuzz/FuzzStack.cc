// libFuzzer harness: slice-stack manifests, as `metamer halftone` opens a stack (HalftoneInput
// on a folder: manifest.json, then slice_NNNNNN.exr). The input is the manifest; the folder
// holds three fixed 4 × 4 slices with the channels a stack has (object, distance, tone_c …
// tone_gamma), written once with OpenImageIO, so a manifest that matches them reads every slice.
// A refusal (InputError, UsageError) is an answer; anything else is a finding.
#include "FuzzCommon.h"

#include <metamer/core/Error.h>
#include <metamer/halftone/HalftoneInput.h>

#include <OpenImageIO/imageio.h>

#include <climits>
#include <cstdio>
#include <vector>

namespace {
void writeSlices() {
    const std::vector<std::string> names = {"object", "distance", "tone_c",    "tone_m",
                                            "tone_y", "tone_k",   "tone_gamma"};
    OIIO::ImageSpec spec(4, 4, int(names.size()), OIIO::TypeDesc::FLOAT);
    spec.channelnames = names;
    std::vector<float> pixels(4 * 4 * names.size());
    for (int z = 0; z < 3; ++z) {
        for (size_t i = 0; i < 16; ++i) {
            float* p = &pixels[i * names.size()];
            p[0] = float((i + z) % 2);     // object id 0 or 1
            p[1] = 0.1f * float(i) - 0.8f; // distance, mm
            for (int c = 2; c < 7; ++c)
                p[c] = float(c) / 10.0f;
        }
        char name[32];
        std::snprintf(name, sizeof name, "slice_%06d.exr", z);
        const std::string path = metamer::fuzz::folder() + "/stack/" + name;
        auto out = OIIO::ImageOutput::create(path);
        if (!out || !out->open(path, spec) ||
            !out->write_image(OIIO::TypeDesc::FLOAT, pixels.data()) || !out->close())
            std::abort();
    }
}
} // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static const bool init = [] {
        std::filesystem::create_directory(metamer::fuzz::folder() + "/stack");
        writeSlices();
        return true;
    }();
    (void)init;
    metamer::fuzz::writeFile("stack/manifest.json", data, size);
    try {
        metamer::HalftoneInput in(metamer::fuzz::folder() + "/stack", 0, INT_MAX);
        const int32_t zEnd = in.dims().z;
        for (int32_t z = 0; z < zEnd && z < 8; ++z)
            (void)in.read(z, z % 2);
    } catch (const metamer::InputError&) {
    } catch (const metamer::UsageError&) {
    }
    return 0;
}
