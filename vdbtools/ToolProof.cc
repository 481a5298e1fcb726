// metamer proof: a physically based soft proof of a material arrangement (docs/proof.md).
#include "Tools.h"

#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/core/RunReport.h>
#include <metamer/proof/Proof.h>

#include <cstdio>
#include <fmt/format.h>

namespace metamer {
namespace cli {

namespace {

/// "WxH" → (W, H).
std::pair<int, int> parseResolution(const std::string& text) {
    const size_t x = text.find_first_of("xX");
    if (x == std::string::npos)
        throw UsageError("--resolution " + text + ": expected WxH, e.g. 512x512");
    const uint64_t w = parseUnsigned("resolution", text.substr(0, x));
    const uint64_t h = parseUnsigned("resolution", text.substr(x + 1));
    if (w < 1 || h < 1 || w > 16384 || h > 16384)
        throw UsageError("--resolution " + text + ": each side must be 1..16384 pixels");
    return {int(w), int(h)};
}

std::string opticsList() {
    std::string s;
    for (const auto& n : virtualPrinterNames())
        s += (s.empty() ? "" : ", ") + n;
    return s;
}

int runProof(const Args& args) {
    // Phase 1: options and output path, before any work.
    const std::string input = args.positional()[0];
    const std::string output = args.get("output");
    checkOutputPath(output, args.positional());
    ProofSettings settings;
    if (args.has("resolution"))
        std::tie(settings.width, settings.height) = parseResolution(args.get("resolution"));
    if (args.has("spp")) {
        const uint64_t spp = args.unsignedInteger("spp");
        if (spp < 1 || spp > 65536)
            throw UsageError("--spp " + args.get("spp") + ": expected 1..65536 samples per pixel");
        settings.samplesPerPixel = int(spp);
    }
    if (args.has("seed")) settings.seed = args.unsignedInteger("seed");
    // The library names the value; the option goes in front.
    auto named = [&](const char* option, auto parse) {
        try {
            return parse(args.get(option));
        } catch (const UsageError& e) {
            throw UsageError(std::string("--") + option + ": " + e.what());
        }
    };
    if (args.has("view")) settings.view = named("view", proofViewFromName);
    if (args.has("light")) settings.light = named("light", proofLightFromName);
    if (args.has("finish")) {
        const std::string f = args.get("finish");
        if (f == "matte")
            settings.finish = SurfaceFinish::Matte;
        else if (f == "polished")
            settings.finish = SurfaceFinish::Polished;
        else
            throw UsageError("--finish " + f + ": expected matte or polished");
    }
    validateProofSettings(settings);
    const bool relative = args.has("relative");
    if (relative && settings.light != ProofLight::Front)
        throw UsageError("--relative needs --light front: it divides by the proof of the "
                         "print's white under the same light");
    ProofOpticsParams opticsParams;
    if (args.has("anisotropy")) opticsParams.anisotropy = args.number("anisotropy");
    const ProofOptics optics = proofOptics(
        virtualPrinterPreset(args.optional("optics").value_or("j750-synthetic")), opticsParams);
    std::optional<Printer> printer;
    if (args.has("printer")) printer = readPrinter(args.get("printer"));

    // Phase 2: read, render, write.
    OpticalVolume volume;
    {
        StageTimer timer("read");
        volume = readOpticalVolume(input, printer ? &*printer : nullptr, optics);
    }
    RunReport::current().addInput(input);
    ProofImage image;
    double seconds = 0;
    {
        StageTimer timer("render");
        image = renderProof(volume, settings);
        seconds = timer.elapsed();
    }
    if (relative) {
        StageTimer timer("white");
        // The print's white: the opaque white (γ = 0) of the same printer, front-lit.
        const glm::dvec3 white = proofOfWhite(optics.media[kOpticalWhite], optics.refractiveIndex,
                                              optics.anisotropy, settings);
        makeRelative(image, white);
        RunReport::current().setValue("relative_white_r", white.x);
        RunReport::current().setValue("relative_white_g", white.y);
        RunReport::current().setValue("relative_white_b", white.z);
    }
    {
        StageTimer timer("write");
        writeProofPng(image, output);
    }
    RunReport& report = RunReport::current();
    report.addOutput(output);
    report.setCount("pixels", uint64_t(image.width) * uint64_t(image.height));
    report.setCount("paths", image.paths);
    report.setCount("collisions", image.collisions);
    report.setCount("truncated_paths", image.truncated);
    report.setValue("noise_mean_standard_error", image.meanStandardError);
    report.setValue("noise_max_standard_error", image.maxStandardError);
    report.setValue("noise_mean_relative_error", image.meanRelativeError);
    report.setValue("ns_per_path", image.paths ? seconds * 1e9 / double(image.paths) : 0.0);
    logInfo(fmt::format("proof: {}x{}, {} samples per pixel, mean standard error {:.4f} "
                        "(relative {:.2f} %), written to {}",
                        image.width, image.height, settings.samplesPerPixel,
                        image.meanStandardError, 100.0 * image.meanRelativeError, output));
    return 0;
}

} // namespace

ToolSpec proofTool() {
    ToolSpec t;
    t.name = "proof";
    t.summary = "render a physically based soft proof (PNG) of a material arrangement";
    t.synopsis = "[options] material.vdb|DIR/ -o proof.png";
    t.description =
        "Renders what the print will look like by spectral volumetric path tracing of its "
        "material arrangement (a material.vdb or material slice stack, as metamer halftone "
        "writes): every voxel's material absorbs and scatters light with coefficients derived "
        "from the virtual printer's Kubelka-Munk constants (sigma_a = K/2, sigma_s' = 4S/3, "
        "Henyey-Greenstein phase function), and the print's surface is a dielectric boundary "
        "of index 1.5, matte (rough) or polished. Materials are matched by name to the printer "
        "description recorded in the input (or --printer) and take the optics of their role.\n"
        "\n"
        "--light front: a D65 disc light from above the camera and a white backdrop; --light "
        "back: a D65 light box with a checker pattern behind the part. The camera is "
        "orthographic. Pixels are sRGB (D65), scaled so that a perfect white diffuser under "
        "the same light (the front backdrop, or the light box's light squares) renders as "
        "1.0. The run report (--report) gives the per-pixel noise (standard error of the "
        "luminance: mean, largest, mean relative) and the time per path. The same inputs and "
        "seed give the same bytes for any --threads. See docs/proof.md.";
    t.options = {
        {"output", 'o', "FILE.png", "Where to write the proof (atomically)."},
        {"light", 0, "front|back",
         "Lighting: front (D65 disc light, white backdrop; default) "
         "or back (checker light box behind the part)."},
        {"view", 0, "front|side|top|iso",
         "Camera: front (looking along +y, default), side "
         "(along -x), top (down the build direction) or iso."},
        {"resolution", 0, "WxH", "Image size in pixels (default 512x512)."},
        {"spp", 0, "N", "Samples (paths) per pixel (default 64)."},
        {"seed", 0, "N", "Seed of the path sampling (default 1)."},
        {"finish", 0, "matte|polished",
         "Surface: matte as printed (rough, default) or "
         "polished (smooth Fresnel)."},
        {"printer", 0, "FILE.json",
         "Printer description that maps the input's material "
         "names to roles (default: the one recorded in the input, "
         "else the J750)."},
        {"optics", 0, "NAME",
         "Virtual printer whose material constants are used: " + opticsList() +
             " (default j750-synthetic)."},
        {"relative", 0, "",
         "Render relative to the proof of the print's white (an opaque white "
         "block, same light and finish), per channel, as media-relative "
         "colour: an opaque in-gamut patch then shows its input colour. "
         "Front light only."},
        {"anisotropy", 0, "G",
         "Henyey-Greenstein g of every material, in (-1, 1) (default "
         "0); sigma_s' is kept, so sigma_s = (4S/3)/(1 - g)."},
    };
    t.minPositional = 1;
    t.maxPositional = 1;
    t.run = runProof;
    return t;
}

static const ToolRegistration sRegistration(80, proofTool);

} // namespace cli
} // namespace metamer
