// metamer simulate: "print" and "measure" a CMYKγ target on the virtual printer.
#include "Tools.h"

#include <metamer/color/VirtualPrinter.h>
#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/core/RunReport.h>
#include <metamer/io/Cgats.h>

namespace metamer {
namespace cli {

namespace {

int runSimulate(const Args& args) {
    const std::string input = args.positional()[0];
    const std::string output = args.get("output");
    checkOutputPath(output, args.positional());
    VirtualPrinterParams params =
        virtualPrinterPreset(args.optional("printer").value_or("j750-synthetic"));
    if (args.has("near-depth")) {
        params.nearDepthMm = args.number("near-depth");
        if (!(params.nearDepthMm > 0.0 && params.nearDepthMm <= 0.5 * params.thicknessMm))
            throw UsageError("--near-depth " + args.get("near-depth") +
                             ": expected a depth in (0, 2] mm (half the 4 mm patch)");
    }
    SimulationOptions options;
    if (args.has("noise")) {
        options.noiseXyz = args.number("noise");
        if (!(options.noiseXyz >= 0.0 && options.noiseXyz < 0.5))
            throw UsageError("--noise " + args.get("noise") + ": expected 0 ≤ SIGMA < 0.5");
        options.noiseAlpha = 2.5 * options.noiseXyz;
    }
    if (args.has("alpha-noise")) {
        options.noiseAlpha = args.number("alpha-noise");
        if (!(options.noiseAlpha >= 0.0 && options.noiseAlpha < 0.5))
            throw UsageError("--alpha-noise " + args.get("alpha-noise") +
                             ": expected 0 ≤ SIGMA < 0.5");
    }
    if (args.has("seed")) options.seed = args.unsignedInteger("seed");
    options.commandLine = args.outputCommandLine();

    CgatsTable target;
    {
        StageTimer timer("read");
        target = readCgats(input);
    }
    RunReport::current().addInput(input);
    CgatsTable measured;
    {
        StageTimer timer("simulate");
        const VirtualPrinter printer(params);
        measured = simulateMeasurements(target, printer, options);
    }
    {
        StageTimer timer("write");
        writeCgats(output, measured);
    }
    RunReport::current().addOutput(output);
    RunReport::current().setCount("patches", measured.rows.size());
    logInfo("simulate: " + std::to_string(measured.rows.size()) + " patches measured on " +
            params.name + ", written to " + output);
    return 0;
}

std::string printerList() {
    std::string s;
    for (const auto& n : virtualPrinterNames())
        s += (s.empty() ? "" : ", ") + n;
    return s;
}

} // namespace

ToolSpec simulateTool() {
    ToolSpec t;
    t.name = "simulate";
    t.summary = "measure a CMYKgamma target on the virtual (synthetic) PolyJet printer";
    t.synopsis = "[options] chart.ti1 -o measured.ti3";
    t.description =
        "Prints and measures every patch of a target on a virtual CMYKWT PolyJet printer: a "
        "physical forward model, not a Neugebauer model. Each 4 mm patch has the material "
        "fractions the halftoner gives it (colour down to the near-surface depth, white "
        "replaced by clear with the paper's tau(gamma, d)); spectral Kubelka-Munk layers "
        "(400-700 nm) with volume-fraction mixing, Saunderson surface correction, a black "
        "backing, CIE 1931 2 degree observer and D50 give XYZ and CIELAB (0/45); the "
        "diffuse transmittance of the slab and a diffusion-dipole edge-loss difference give "
        "the absolute translucency alpha, anchored so the white is 0.786 at gamma 0 and 0.201 "
        "at gamma 1. The material constants are synthetic; see docs/virtual-printer.md.\n"
        "\n"
        "The target needs columns CMYK_C CMYK_M CMYK_Y CMYK_K (0..100) and may have GAMMA "
        "(0..100, 0 when absent). Writes a CTI3 table with SAMPLE_ID, the tones, XYZ_X XYZ_Y "
        "XYZ_Z (Y = 100 for a perfect diffuser), LAB_L LAB_A LAB_B (D50) and ALPHA. The "
        "output is deterministic, with or without noise.";
    t.options = {
        {"output", 'o', "FILE.ti3", "Where to write the measurements (atomically)."},
        {"printer", 0, "NAME",
         "Which virtual printer: " + printerList() + " (default j750-synthetic)."},
        {"near-depth", 0, "MM",
         "Depth in mm down to which colour is printed (default 0.5; "
         "match the halftoner's --near-depth)."},
        {"noise", 0, "SIGMA",
         "Measurement noise: XYZ times (1 + SIGMA n), n standard normal "
         "(e.g. 0.002); alpha noise defaults to 2.5 SIGMA."},
        {"alpha-noise", 0, "SIGMA", "Absolute standard deviation of the alpha noise."},
        {"seed", 0, "N", "Seed of the noise (default 1)."},
    };
    t.minPositional = 1;
    t.maxPositional = 1;
    t.run = runSimulate;
    return t;
}

static const ToolRegistration sRegistration(31, simulateTool);

} // namespace cli
} // namespace metamer
