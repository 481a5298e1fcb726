// metamer profile: measurements (.ti3) → printer model → colour-and-translucency DeviceLink;
// `metamer profile check` measures the stored model's prediction error (like profcheck).
#include "Tools.h"

#include <metamer/color/ColorMath.h>
#include <metamer/color/Profile.h>
#include <metamer/color/Separator.h>
#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/core/RunReport.h>
#include <metamer/io/Cgats.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <fmt/format.h>
#include <iostream>

namespace metamer {
namespace cli {

namespace {

std::string fixed(double v, int digits) {
    return fmt::format("{:.{}f}", v, digits);
}

ProfileOptions profileOptions(const Args& args) {
    ProfileOptions o;
    if (args.has("grid")) {
        o.gridSize = args.integer("grid");
        if (o.gridSize < 2 || o.gridSize > 33)
            throw UsageError("--grid " + args.get("grid") + ": expected 2..33 nodes per input");
    }
    if (args.has("black")) {
        const std::string b = args.get("black");
        if (b == "min")
            o.blackGeneration = 0.0;
        else if (b == "medium")
            o.blackGeneration = 0.5;
        else if (b == "max")
            o.blackGeneration = 1.0;
        else {
            o.blackGeneration = args.number("black");
            if (o.blackGeneration < 0 || o.blackGeneration > 1)
                throw UsageError("--black " + b + ": expected min, medium, max or 0..1");
        }
    }
    if (args.has("gamma-levels")) {
        o.gammaSamples = args.integer("gamma-levels");
        if (o.gammaSamples < 2 || o.gammaSamples > 101)
            throw UsageError("--gamma-levels " + args.get("gamma-levels") + ": expected 2..101");
    }
    if (args.has("yule-nielsen")) {
        o.yuleNielsen = args.number("yule-nielsen");
        if (o.yuleNielsen != 0 && (o.yuleNielsen < 1 || o.yuleNielsen > 20))
            throw UsageError("--yule-nielsen " + args.get("yule-nielsen") +
                             ": expected 1..20, or 0 to fit it");
    }
    return o;
}

int runCheck(const Args& args) {
    if (args.positional().size() != 3)
        throw UsageError("profile check: expected PROFILE.icc MEASURED.ti3");
    if (args.has("output")) throw UsageError("profile check writes no file; drop --output");
    const std::string profilePath = args.positional()[1];
    const std::string measuredPath = args.positional()[2];
    const DeviceLink link = readDeviceLink(profilePath);
    if (!hasPrinterModel(link))
        throw InputError("profile check: " + profilePath +
                         ": the profile carries no printer model (not made by metamer profile)");
    const PatchSet measured = patchesFromCgats(readCgats(measuredPath));
    if (link.printer.hasGamma() && !measured.hasGamma)
        logWarning("profile check: " + measuredPath +
                   " has no GAMMA column; its patches are taken as γ = 0");
    RunReport::current().addInput(profilePath);
    RunReport::current().addInput(measuredPath);
    const ModelCheck c = checkPrinterModel(link.printer, measured);
    if (args.has("json")) {
        nlohmann::json j = {{"patches", c.patches},
                            {"dE00_mean", c.dE00Mean},
                            {"dE00_median", c.dE00Median},
                            {"dE00_p95", c.dE00P95},
                            {"dE00_max", c.dE00Max}};
        j["dalpha_mean"] = c.hasAlpha ? nlohmann::json(c.dAlphaMean) : nlohmann::json();
        j["dalpha_max"] = c.hasAlpha ? nlohmann::json(c.dAlphaMax) : nlohmann::json();
        std::cout << j.dump() << "\n";
    } else {
        std::cout << "patches " << c.patches << "\n"
                  << "dE00 mean " << fixed(c.dE00Mean, 3) << ", median " << fixed(c.dE00Median, 3)
                  << ", p95 " << fixed(c.dE00P95, 3) << ", max " << fixed(c.dE00Max, 3) << "\n";
        if (c.hasAlpha)
            std::cout << "|dalpha| mean " << fixed(c.dAlphaMean, 4) << ", max "
                      << fixed(c.dAlphaMax, 4) << "\n";
    }
    return 0;
}

int runProfile(const Args& args) {
    if (!args.positional().empty() && args.positional()[0] == "check") return runCheck(args);
    if (args.positional().size() != 1)
        throw UsageError("profile: expected one MEASURED.ti3 (or: profile check PROFILE MEASURED)");
    if (args.has("json")) throw UsageError("--json belongs to `metamer profile check`");
    const std::string input = args.positional()[0];
    const std::string output = args.get("output");
    checkOutputPath(output, args.positional());
    const ProfileOptions options = profileOptions(args);

    PatchSet measured;
    {
        StageTimer timer("read");
        measured = patchesFromCgats(readCgats(input));
    }
    RunReport::current().addInput(input);
    PrinterModel model;
    {
        StageTimer timer("model");
        PrinterModel::Options mo;
        mo.yuleNielsen = options.yuleNielsen;
        model = PrinterModel::fit(measured, mo);
    }
    std::string grid;
    for (int d = 0; d < (model.hasGamma() ? 5 : 4); ++d)
        grid += (d ? " x " : "") + std::to_string(model.levels(d).size());
    logInfo("profile: " + std::to_string(measured.patches.size()) + " patches, grid " + grid +
            (model.hasGamma() ? " (CMYKγ)" : " (CMYK)") + ", Yule–Nielsen n " +
            fixed(model.yuleNielsen(), 3) + (model.hasAlpha() ? ", with α" : ", no α"));
    DeviceLink link;
    {
        StageTimer timer("separation");
        link = buildDeviceLink(model, options);
    }
    link.description = args.has("description") ? args.get("description")
                                               : "Metamer Lab+alpha -> CMYK+gamma (" + input + ")";
    {
        StageTimer timer("write");
        writeDeviceLink(output, link);
    }
    RunReport::current().addOutput(output);
    // Neutrality of the opaque greys as the model predicts them (a printer's own tinge shows
    // only in a print: docs/benchmarks-log.md measures it on the virtual printer).
    const glm::dvec3 white = model.xyz({0, 0, 0, 0, 0});
    const GreyRampNeutrality grey = greyRampNeutrality(Separator(link), [&](const Tone& t) {
        const glm::dvec3 lab = xyzToLab(model.xyz(t) * kD50White / white); // media-relative
        return std::array<double, 3>{lab.x, lab.y, lab.z};
    });
    logInfo("profile: grey ramp L* 10-95 at alpha 1 through the model: mean |a*| " +
            fixed(grey.meanAbsA, 3) + ", |b*| " + fixed(grey.meanAbsB, 3) + " (max " +
            fixed(grey.maxAbsA, 3) + ", " + fixed(grey.maxAbsB, 3) + "), mean K " +
            fixed(grey.meanK, 3));
    const ModelCheck fit = checkPrinterModel(model, measured);
    logInfo("profile: model vs its own measurements: dE00 mean " + fixed(fit.dE00Mean, 3) +
            ", max " + fixed(fit.dE00Max, 3) + "; wrote " + output);
    return 0;
}

} // namespace

ToolSpec profileTool() {
    ToolSpec t;
    t.name = "profile";
    t.summary = "printer profile (ICC DeviceLink Lab+α → CMYKγ) from measurements; check one";
    t.synopsis = "[options] MEASURED.ti3 -o PRINTER.icc | check [--json] PRINTER.icc MEASURED.ti3";
    t.description =
        "Fits the printer model of the paper's §5.2 to CGATS measurements (columns CMYK_C CMYK_M "
        "CMYK_Y CMYK_K and GAMMA in 0..100, XYZ_X XYZ_Y XYZ_Z or LAB_L LAB_A LAB_B, ALPHA): a "
        "cellular Neugebauer model in XYZα on whatever complete grid of levels the data holds, "
        "with 2-D Murray–Davies linearisation per γ from the single-colorant ramps and a fitted "
        "Yule–Nielsen n. Without a GAMMA column it is an ordinary CMYK model. It then applies "
        "media-relative scaling, relative α and opaque-relative processing (eqs. 4–6), gamut-maps "
        "colour first, into the opaque gamut, and then α (hue-preserving), separates with the "
        "black-generation rule and "
        "writes an ICC v2 DeviceLink (lut16, the same number of nodes for each input; inputs "
        "L/100, (a+128)/255, (b+128)/255, relative α; outputs C, M, Y, K, γ in 0..1) that lcms2 "
        "and ArgyllCMS read. The printer model is stored in the profile.\n"
        "\n"
        "`metamer profile check PRINTER.icc MEASURED.ti3` prints the stored model's prediction "
        "error against measurements: ΔE00 (CIELAB D50, absolute) mean, median, p95, max and "
        "|Δα| mean, max; with --json one JSON object with keys dE00_mean, dE00_median, dE00_p95, "
        "dE00_max, dalpha_mean, dalpha_max (null without α), patches.";
    t.options = {
        {"output", 'o', "PRINTER.icc", "Where to write the profile (atomically)."},
        {"grid", 0, "N", "Nodes per input of the lookup table, 2..33 (default 17: 17^4 nodes)."},
        {"black", 0, "min|medium|max|G",
         "Black generation: K = Kmin + G (Kmax - Kmin), where [Kmin, Kmax] is the range of K "
         "with which the other tones still reach the colour and its α; min is G = 0 (the "
         "default and the paper's choice: black only where the colour and α cannot be reached "
         "without it), medium 0.5, max 1 (maximum black, full GCR), or G itself, 0..1."},
        {"gamma-levels", 0, "N",
         "γ levels of the lattice of forward samples that seed the solves (and bound the search "
         "for each colour's α range), 2..101 (default 11)."},
        {"yule-nielsen", 0, "N",
         "Yule–Nielsen n of the model, 1..20; default (or 0): fitted on the measurements by "
         "predicting every other grid level from the rest."},
        {"description", 0, "TEXT", "The profile's description tag."},
        {"json", 0, "", "With `check`: print one JSON object."},
    };
    t.minPositional = 1;
    t.maxPositional = 3;
    t.run = runProfile;
    return t;
}

static const ToolRegistration sRegistration(32, profileTool);

} // namespace cli
} // namespace metamer
