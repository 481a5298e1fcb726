// metamer layout: scenes or meshes, copied and packed onto the build plate → a tray scene.
#include "Cli.h"
#include "Tools.h"

#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/core/RunReport.h>
#include <metamer/layout/Layout.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fmt/format.h>

namespace metamer {
namespace cli {

namespace {

/// "490x390" or "490x390x200" (mm).
void parsePlate(const std::string& text, LayoutSettings& settings) {
    std::vector<double> sides;
    size_t start = 0;
    for (;;) {
        const size_t x = text.find_first_of("xX", start);
        const std::string part = text.substr(start, x == std::string::npos ? x : x - start);
        char* end = nullptr;
        const double v = std::strtod(part.c_str(), &end);
        if (part.empty() || *end != '\0' || !std::isfinite(v) || !(v > 0))
            throw UsageError("--plate " + text +
                             ": expected WIDTHxDEPTH or WIDTHxDEPTHxHEIGHT "
                             "in mm, each positive (e.g. 490x390)");
        sides.push_back(v);
        if (x == std::string::npos) break;
        start = x + 1;
    }
    if (sides.size() < 2 || sides.size() > 3)
        throw UsageError("--plate " + text +
                         ": expected WIDTHxDEPTH or WIDTHxDEPTHxHEIGHT in "
                         "mm (e.g. 490x390)");
    settings.plateWidth = sides[0];
    settings.plateDepth = sides[1];
    if (sides.size() == 3) settings.plateHeight = sides[2];
}

int runLayout(const Args& args) {
    // Phase 1: everything the command line says is checked before any work starts.
    const bool toFile = args.has("output");
    const std::string output = toFile ? args.get("output") : "";
    LayoutSettings settings;
    parsePlate(args.get("plate"), settings);
    if (args.has("gap")) {
        settings.gap = args.number("gap");
        if (!(settings.gap >= 0)) throw UsageError("--gap must be 0 or more mm");
    }
    if (args.has("copies")) {
        settings.copies = args.integer("copies");
        if (settings.copies < 1) throw UsageError("--copies must be at least 1");
    }
    settings.read = sceneOverrides(args).read;
    std::vector<Scene> inputs;
    std::vector<std::string> meshes;
    for (const auto& in : args.positional()) {
        inputs.push_back(isSceneFile(in) ? readScene(in) : sceneFromMeshFiles({in}));
        for (const auto& o : inputs.back().objects)
            meshes.push_back(o.mesh);
    }
    if (toFile) {
        checkOutputPath(output, args.positional());
        checkOutputPath(output, meshes);
    }

    // Phase 2: the work.
    const LayoutResult layout = layoutScenes(inputs, settings);
    auto& report = RunReport::current();
    for (const auto& in : layout.inputs)
        report.addInput(in);
    if (toFile) {
        writeScene(output, layout.tray);
        report.addOutput(output);
    } else {
        std::fputs(sceneJson(layout.tray, ".").c_str(), stdout);
    }
    report.setCount("parts", layout.items.size());
    report.setCount("objects", layout.tray.objects.size());
    if (verbosity() >= Verbosity::Normal) {
        std::fputs(fmt::format("layout: {} parts ({} scene objects) on the {:g} × {:g} mm plate, "
                               "using {:.1f} × {:.1f} mm{}{}\n",
                               layout.items.size(), layout.tray.objects.size(), settings.plateWidth,
                               settings.plateDepth, layout.used.x, layout.used.y,
                               toFile ? " → " : "", output)
                       .c_str(),
                   stderr);
    }
    return 0;
}

} // namespace

ToolSpec layoutTool() {
    ToolSpec t;
    t.name = "layout";
    t.summary = "pack copies of scenes or meshes onto the build plate → a tray scene";
    t.synopsis = "[options] SCENE.json|MESH... --plate WxD [--copies N] [-o tray.json]";
    t.description =
        "Reads each input (a scene file, or a mesh as a scene of one object) as it would print "
        "alone — its own scale or size, glTF in metres — and places --copies copies of each "
        "onto a plate of --plate millimetres, --gap apart, all standing on z = 0. A scene is "
        "one rigid group: its objects keep their relative positions and priorities, and "
        "objects with a shader get a shader_box (their copy's bounding box) so that plane-cut "
        "and gradient shade each copy as they shaded the scene alone. The "
        "footprint of a group is the x/y bounding box of its vertices as placed.\n"
        "\n"
        "Packing is by shelves: groups are taken by decreasing depth (y), then width (x); each "
        "goes into the first row from the plate's front that still has room along x, else a "
        "new row starts behind the last. Nothing is rotated. If not all copies fit, nothing is "
        "written and the message says how many did.\n"
        "\n"
        "The output is a scene file with one object per placed scene object, named NAME#COPY, "
        "whose transform takes its mesh from its own units to plate millimetres, and without "
        "scale or size: `metamer print tray.json` prints it at real size (giving --size or "
        "--scale there would rescale the whole tray). Mesh paths are relative to the output's "
        "folder (absolute when the two share no folder below the root). Without -o the scene goes "
        "to standard output, its paths relative to the "
        "working folder. Each mesh file is read once, however many copies use it.";
    t.options = {
        {"output", 'o', "FILE.json",
         "The tray scene to write (written atomically); default: "
         "standard output."},
        {"plate", 0, "WxD[xH]",
         "The build plate in mm, width along x by depth along y, and "
         "optionally the height along z that every group must fit "
         "(a J750 tray: 490x390x200). Required."},
        {"copies", 0, "N", "Copies of each input (default 1)."},
        {"gap", 0, "MM",
         "Space between the parts' footprints in mm (default " +
             formatNumber(LayoutSettings{}.gap) +
             "); the parts may "
             "touch the plate's edges."},
    };
    for (const auto& o : sceneOptions())
        if (o.name == "missing-texture") t.options.push_back(o);
    t.minPositional = 1;
    t.maxPositional = SIZE_MAX;
    t.run = runLayout;
    return t;
}

static const ToolRegistration sRegistration(5, layoutTool);

} // namespace cli
} // namespace metamer
