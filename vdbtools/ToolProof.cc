// metamer proof: a physically based soft proof of a material arrangement (docs/proof.md).
#include "Tools.h"

#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/core/RunReport.h>
#include <metamer/proof/Proof.h>

#include <algorithm>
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

/// The statistics of a turntable's frames as one image's: counts summed, means averaged,
/// largest values the largest (the pixels of the first frame).
ProofImage summarise(const std::vector<ProofImage>& frames) {
    ProofImage all = frames.front();
    for (size_t i = 1; i < frames.size(); ++i) {
        const ProofImage& f = frames[i];
        all.paths += f.paths;
        all.collisions += f.collisions;
        all.truncated += f.truncated;
        all.meanStandardError += f.meanStandardError;
        all.meanRelativeError += f.meanRelativeError;
        all.meanSamplesPerPixel += f.meanSamplesPerPixel;
        all.convergedFraction += f.convergedFraction;
        all.maxStandardError = std::max(all.maxStandardError, f.maxStandardError);
        all.maxRelativeError = std::max(all.maxRelativeError, f.maxRelativeError);
        all.maxSamplesTaken = std::max(all.maxSamplesTaken, f.maxSamplesTaken);
    }
    const double n = double(frames.size());
    all.meanStandardError /= n;
    all.meanRelativeError /= n;
    all.meanSamplesPerPixel /= n;
    all.convergedFraction /= n;
    return all;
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
    if (args.has("light") && args.get("light").rfind("env:", 0) == 0) {
        // An environment map, read now: an unreadable one fails before any work.
        const std::string map = args.get("light").substr(4);
        if (map.empty()) throw UsageError("--light env:FILE needs the map's file");
        settings.light = ProofLight::Environment;
        settings.environment = std::make_shared<EnvironmentMap>(readEnvironmentMap(map));
        RunReport::current().addInput(map);
    } else if (args.has("light")) {
        settings.light = named("light", proofLightFromName);
    }
    if (args.has("finish")) {
        const std::string f = args.get("finish");
        if (f == "matte")
            settings.finish = SurfaceFinish::Matte;
        else if (f == "polished")
            settings.finish = SurfaceFinish::Polished;
        else
            throw UsageError("--finish " + f + ": expected matte or polished");
    }
    int frames = 0; // a turntable's frames; 0: one view
    std::vector<std::string> outputs = {output};
    if (args.has("turntable")) {
        frames = int(std::min<uint64_t>(parseUnsigned("turntable", args.get("turntable")), 1000));
        outputs = turntablePaths(output, frames);
        for (const auto& path : outputs)
            checkOutputPath(path, args.positional());
    }
    if (args.has("noise")) {
        settings.targetNoise = args.number("noise");
        if (!(settings.targetNoise > 0 && settings.targetNoise < 1))
            throw UsageError("--noise " + args.get("noise") +
                             ": expected a relative noise in (0, 1), e.g. 0.02");
        settings.maxSamplesPerPixel = 4096;
    }
    if (args.has("max-spp")) {
        if (!args.has("noise")) throw UsageError("--max-spp needs --noise");
        settings.maxSamplesPerPixel =
            int(std::min<uint64_t>(parseUnsigned("max-spp", args.get("max-spp")), 1u << 20));
    }
    uint64_t maxVoxels = 1ull << 30;
    if (args.has("max-voxels")) {
        maxVoxels = parseUnsigned("max-voxels", args.get("max-voxels"));
        if (maxVoxels < 1) throw UsageError("--max-voxels must be at least 1");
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
    OpticalReadInfo readInfo;
    {
        StageTimer timer("read");
        volume =
            readOpticalVolume(input, printer ? &*printer : nullptr, optics, maxVoxels, &readInfo);
    }
    RunReport::current().addInput(input);
    if (readInfo.stride != glm::ivec3(1)) {
        char line[256];
        std::snprintf(line, sizeof line,
                      "proof: %d x %d x %d voxels are over --max-voxels; rendering every "
                      "%d, %d, %d-th voxel (%d x %d x %d)",
                      readInfo.fineDims.x, readInfo.fineDims.y, readInfo.fineDims.z,
                      readInfo.stride.x, readInfo.stride.y, readInfo.stride.z, volume.dims.x,
                      volume.dims.y, volume.dims.z);
        logWarning(line);
    }
    RunReport::current().setCount("read_stride_x", uint64_t(readInfo.stride.x));
    RunReport::current().setCount("read_stride_y", uint64_t(readInfo.stride.y));
    RunReport::current().setCount("read_stride_z", uint64_t(readInfo.stride.z));
    ProofImage image;
    std::vector<ProofImage> turntable;
    double seconds = 0;
    {
        StageTimer timer("render");
        if (frames > 0) {
            turntable = renderTurntable(volume, settings, frames);
            image = summarise(turntable);
        } else {
            image = renderProof(volume, settings);
        }
        seconds = timer.elapsed();
    }
    if (relative && frames > 0) {
        StageTimer timer("white");
        const glm::dvec3 white = proofOfWhite(optics.media[kOpticalWhite], optics.refractiveIndex,
                                              optics.anisotropy, settings);
        for (ProofImage& frame : turntable)
            makeRelative(frame, white);
        image = summarise(turntable);
        RunReport::current().setValue("relative_white_r", white.x);
        RunReport::current().setValue("relative_white_g", white.y);
        RunReport::current().setValue("relative_white_b", white.z);
    } else if (relative) {
        StageTimer timer("white");
        // The print's white: the opaque white (γ = 0) of the same printer, front-lit.
        const glm::dvec3 white = proofOfWhite(optics.media[kOpticalWhite], optics.refractiveIndex,
                                              optics.anisotropy, settings);
        makeRelative(image, white);
        RunReport::current().setValue("relative_white_r", white.x);
        RunReport::current().setValue("relative_white_g", white.y);
        RunReport::current().setValue("relative_white_b", white.z);
    }
    if (frames > 0) {
        // Every frame is rendered before the first is written: a failure leaves none.
        StageTimer timer("write");
        for (int i = 0; i < frames; ++i) {
            writeProofPng(turntable[size_t(i)], outputs[size_t(i)]);
            RunReport::current().addOutput(outputs[size_t(i)]);
        }
        RunReport::current().setCount("frames", uint64_t(frames));
    } else {
        StageTimer timer("write");
        writeProofPng(image, output);
    }
    RunReport& report = RunReport::current();
    if (frames == 0) report.addOutput(output);
    report.setValue("samples_per_pixel_mean", image.meanSamplesPerPixel);
    report.setCount("samples_per_pixel_max", uint64_t(image.maxSamplesTaken));
    report.setValue("noise_max_relative_error", image.maxRelativeError);
    if (settings.targetNoise > 0) {
        report.setValue("noise_target", settings.targetNoise);
        report.setValue("noise_converged_fraction", image.convergedFraction);
        char line[200];
        std::snprintf(line, sizeof line,
                      "proof: refined to relative noise %.4f (mean; largest %.4f), %.1f samples "
                      "per pixel on average; %.1f %% of pixels reached %.4f",
                      image.meanRelativeError, image.maxRelativeError, image.meanSamplesPerPixel,
                      100.0 * image.convergedFraction, settings.targetNoise);
        logInfo(line);
    }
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
    t.synopsis = "[options] JOB.gcvf|JOBDIR/|material.vdb|DIR/ -o proof.png";
    t.description =
        "Renders what the print will look like by spectral volumetric path tracing of its "
        "material arrangement (a material.vdb or material slice stack, as metamer halftone "
        "writes, or a finished GrabCAD job, .gcvf or job folder, read back through its "
        "materials' colours at the job's voxel size): every voxel's material absorbs and scatters "
        "light with coefficients derived "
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
        {"light", 0, "front|back|env:FILE",
         "Lighting: front (D65 disc light, white backdrop; default), "
         "back (checker light box behind the part) or env:FILE, an "
         "equirectangular HDR environment map (.hdr, .exr, anything OpenImageIO reads; linear "
         "RGB, 1 = the radiance that lights a white diffuser to 1)."},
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
        {"turntable", 0, "N",
         "Render N views turned about the vertical axis by 360/N degrees each, all at one "
         "scale, written as OUT-000.png, OUT-001.png, ... (1..360)."},
        {"noise", 0, "X",
         "Progressive: each pixel takes passes of --spp samples (at least 4) until the "
         "standard error of its luminance (from its passes' means) over max(Y, 0.05) is at "
         "most X (e.g. 0.02), or it has --max-spp. --spp 31 makes a pass one sample a band."},
        {"max-spp", 0, "N",
         "With --noise: the most samples per pixel, rounded down to whole passes, at least "
         "two (default 4096)."},
        {"max-voxels", 0, "N",
         "Voxel budget: a larger input is point-sampled to fit, every k-th voxel per axis "
         "(default 1073741824, one byte each)."},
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
