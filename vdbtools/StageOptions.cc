// Option groups shared by the stage tools and `metamer print`, so one option means the same
// thing (name, argument, default, check) wherever it appears.
#include "Tools.h"

#include <metamer/core/Error.h>

#include <cstdio>
#include <cstdlib>
#include <fmt/format.h>

namespace metamer {
namespace cli {

std::string formatNumber(double v) {
    return fmt::format("{:g}", v);
}

std::pair<int32_t, int32_t> parseSliceRange(const std::string& text) {
    const size_t colon = text.find(':');
    if (colon == std::string::npos)
        throw UsageError("--slices " + text + ": expected A:B (first slice, one past the last)");
    auto part = [&](const std::string& s, int32_t fallback) {
        if (s.empty()) return fallback;
        char* end = nullptr;
        const long v = std::strtol(s.c_str(), &end, 10);
        if (end != s.c_str() + s.size() || v < 0 || v > INT32_MAX)
            throw UsageError("--slices " + text + ": '" + s + "' is not a slice number");
        return int32_t(v);
    };
    const int32_t a = part(text.substr(0, colon), 0);
    const int32_t b = part(text.substr(colon + 1), INT32_MAX);
    if (b <= a) throw UsageError("--slices " + text + ": the range is empty");
    return {a, b};
}

OptionSpec profileOption() {
    return {"profile", 'p', "LINK.icc",
            "The printer profile: a Lab+α → CMYK+γ ICC DeviceLink made by `metamer profile` "
            "(default: the profile shipped with Metamer, built from the virtual J750)."};
}

std::string pipesParagraph() {
    return "\n\nA VDB input or output given as - is standard input or output, so tools chain "
           "through pipes: metamer voxelize scene.json -o - | metamer distance - -o - | metamer "
           "separate - -o - | metamer halftone - -o job/. Standard output gets the file once it "
           "is complete; messages and progress go to standard error.";
}

OptionSpec slicesOption() {
    return {"slices", 0, "A:B",
            "Only slices A to B−1 (either may be left out); they equal the same slices of a "
            "full run."};
}

OptionSpec nearDepthOption(double defaultMm) {
    return {"near-depth", 0, "MM",
            "Halftone C, M, Y, K only up to this depth below the surface; deeper voxels are "
            "white (default " +
                formatNumber(defaultMm) + " mm)."};
}

double nearDepthSetting(const Args& args, double fallbackMm, double maxMm) {
    if (!args.has("near-depth")) return fallbackMm;
    const double mm = args.number("near-depth");
    if (!(mm > 0 && mm <= maxMm))
        throw UsageError("--near-depth " + args.get("near-depth") + ": expected a depth in (0, " +
                         formatNumber(maxMm) + "] mm");
    return mm;
}

std::vector<OptionSpec> halftoneOptions() {
    const HalftoneOptions d;
    return {
        nearDepthOption(d.nearDepthMm),
        {"threshold", 0, "T",
         "t of the paper's eq. 3, in (0, 1): translucency up to γ = t is made near the surface, "
         "the rest deeper (default " +
             formatNumber(d.threshold) + ")."},
        {"seed", 0, "N", "Seed of the white → clear randomness (default 0)."},
        {"printer", 0, "FILE.json",
         "Printer description: materials, their order and display colours, voxel size, layer "
         "modes (default: Stratasys J750 with C, M, Y, K, W, T)."},
    };
}

HalftoneOptions halftoneSettings(const Args& args) {
    HalftoneOptions o;
    o.nearDepthMm = nearDepthSetting(args, o.nearDepthMm, 1000.0);
    if (args.has("threshold")) {
        o.threshold = args.number("threshold");
        if (!(o.threshold > 0 && o.threshold < 1))
            throw UsageError("--threshold must lie strictly between 0 and 1");
    }
    if (args.has("seed")) o.seed = args.unsignedInteger("seed");
    return o;
}

Printer printerSettings(const Args& args) {
    return args.has("printer") ? readPrinter(args.get("printer")) : defaultPrinter();
}

std::vector<OptionSpec> exportOptions() {
    return {
        {"layer", 0, "UM",
         "Printer layer thickness in µm, one of the printer description's layer modes "
         "(default its first: 27 on the J750, whose high-quality mode is 14); slices are "
         "repeated or resampled to it."},
    };
}

GcvfOptions gcvfSettings(const Args& args, bool zip, const Printer& printer) {
    double layerUm = 0; // the printer's first layer mode
    if (args.has("layer")) {
        layerUm = args.number("layer");
        if (!(layerUm > 0)) throw UsageError("--layer " + args.get("layer") + ": expected µm");
    }
    GcvfOptions o;
    try {
        o = gcvfOptionsFor(printer, layerUm);
    } catch (const UsageError& e) {
        throw UsageError("--layer " + args.get("layer") + ": " + e.what());
    }
    o.zip = zip;
    return o;
}

} // namespace cli
} // namespace metamer
