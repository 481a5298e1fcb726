// metamer chart: the CMYKγ characterisation target (or random check patches) as CGATS .ti1,
// and optionally its printable layout as scene files.
#include "Tools.h"

#include <metamer/color/Chart.h>
#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/core/RunReport.h>
#include <metamer/io/Cgats.h>

namespace metamer {
namespace cli {

namespace {

int runChart(const Args& args) {
    const std::string output = args.get("output");
    checkOutputPath(output, {});
    const std::optional<std::string> layoutDir = args.optional("layout");
    if (layoutDir) {
        checkOutputPath(*layoutDir, {}, "--layout");
        checkDistinctOutputs({{"--output", output}, {"--layout", *layoutDir}});
    }
    ChartLayoutOptions layout;
    if (args.has("patch-size")) layout.patchMm = args.number("patch-size");
    if (args.has("seed") && !args.has("random")) throw UsageError("--seed: only with --random");
    const uint64_t seed = args.has("seed") ? args.unsignedInteger("seed") : 1;
    long long randomCount = -1;
    if (args.has("random")) {
        randomCount = args.integer("random");
        if (randomCount < 1)
            throw UsageError("--random " + args.get("random") + ": expected N ≥ 1");
    }
    if (layoutDir && (!(layout.patchMm >= 8.0) || patchesPerPlate(layout) == 0))
        throw UsageError("--patch-size " + args.get("patch-size") +
                         ": a patch must be at least 8 mm (the α measurement illuminates 8 mm) "
                         "and fit on the 490 × 390 mm tray");

    std::vector<Tone> tones;
    std::string descriptor;
    if (randomCount > 0) {
        tones = randomTones(size_t(randomCount), seed);
        descriptor = "Metamer CMYKgamma check target: " + std::to_string(randomCount) +
                     " random patches, seed " + std::to_string(seed);
    } else {
        tones = characterizationTones();
        descriptor = "Metamer CMYKgamma characterisation target: 5^5 grid and 4 x 11^2 "
                     "linearisation ramps";
    }
    {
        StageTimer timer("write");
        writeCgats(output, chartTable(tones, descriptor));
        RunReport::current().addOutput(output);
        if (layoutDir) {
            const size_t plates = writeChartLayout(*layoutDir, tones, layout);
            RunReport::current().setCount("plates", plates);
            RunReport::current().addOutput(*layoutDir);
            logInfo("chart: layout of " + std::to_string(plates) + " plate(s) in " + *layoutDir);
        }
    }
    RunReport::current().setCount("patches", tones.size());
    logInfo("chart: " + std::to_string(tones.size()) + " patches written to " + output);
    return 0;
}

} // namespace

ToolSpec chartTool() {
    ToolSpec t;
    t.name = "chart";
    t.summary = "the CMYKgamma characterisation target (or random check patches) as CGATS";
    t.synopsis = "[options] -o chart.ti1 [--layout DIR/]";
    t.description =
        "Writes the printer characterisation target of the paper's section 5.2 as a CGATS .ti1 "
        "table (sheet type CTI1; columns SAMPLE_ID CMYK_C CMYK_M CMYK_Y CMYK_K GAMMA, tonal "
        "values 0..100): every element of {0, 25, 50, 75, 100}^5 (3125 patches, for the "
        "cellular Neugebauer model) and the 4 x 11^2 linearisation ramps (each colorant at 0, "
        "10, ..., 100 for each gamma 0, 10, ..., 100, the other colorants 0). Patches the grid "
        "and the ramps share are written once: 3549 patches.\n"
        "\n"
        "With --random N, writes N uniformly random CMYKgamma patches instead (values in 0.01 "
        "steps), to check a profile on patches it was not fitted to.\n"
        "\n"
        "With --layout DIR/, also writes the printable layout: one scene file per 490 x 390 mm "
        "tray (plate-01.json, ...), each patch a box 4 mm thick with its raw tones as the "
        "scene key \"cmykg\" (0..1, bypassing separation), the meshes under DIR/meshes/, and "
        "layout.json mapping SAMPLE_ID to plate and position.";
    t.options = {
        {"output", 'o', "FILE.ti1", "Where to write the target (atomically)."},
        {"random", 0, "N", "N random patches instead of the characterisation target."},
        {"seed", 0, "S", "Seed of --random (default 1)."},
        {"layout", 0, "DIR/", "Also write the printable layout (scene files and box meshes)."},
        {"patch-size", 0, "MM",
         "Side of a layout patch in mm (default 12; at least 8, the "
         "alpha measurement's illuminated area)."},
    };
    t.minPositional = 0;
    t.maxPositional = 0;
    t.run = runChart;
    return t;
}

static const ToolRegistration sRegistration(30, chartTool);

} // namespace cli
} // namespace metamer
