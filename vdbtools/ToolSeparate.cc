// metamer separate: sRGB+α → CIELAB D50 + α → CMYKγ through a profile, on a surface.vdb, a
// volume.vdb or a slice stack; or on one colour given on the command line.
#include "Tools.h"

#include <metamer/color/SeparateGrids.h>
#include <metamer/color/Separator.h>
#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/core/RunReport.h>
#include <metamer/io/VdbFile.h>

#include <openvdb/io/File.h>

#include <cstdio>
#include <filesystem>
#include <fmt/format.h>
#include <iostream>

namespace metamer {
namespace cli {

namespace {

namespace fs = std::filesystem;

std::string vdbFormat(const std::string& path) {
    openvdb::initialize();
    checkVdbFile(path);
    try {
        openvdb::io::File file(inputPath(path));
        file.open(/*delayLoad=*/true);
        const auto meta = file.getMetadata();
        file.close();
        return meta->metaValue<std::string>("metamer:format");
    } catch (const openvdb::Exception& e) {
        throw InputError("separate: " + path + ": not a metamer surface.vdb or volume.vdb (" +
                         excerpt(e.what(), 300) + ")");
    }
}

void printTone(const ToneValues& t) {
    std::cout << fmt::format("C {:.6f} M {:.6f} Y {:.6f} K {:.6f} gamma {:.6f}", t[0], t[1], t[2],
                             t[3], t[4])
              << "\n";
}

int runSeparate(const Args& args) {
    const std::string profile = args.has("profile") ? args.get("profile") : "";
    const bool single = args.has("lab") || args.has("rgba");
    if (args.has("lab") && args.has("rgba")) throw UsageError("give --lab or --rgba, not both");
    if (single) {
        if (!args.positional().empty() || args.has("output"))
            throw UsageError("--lab/--rgba print the tones; give no input or --output");
        const bool lab = args.has("lab");
        const auto v = args.numbers(lab ? "lab" : "rgba", 4);
        if (v[3] < 0 || v[3] > 1) throw UsageError("alpha must lie in 0..1");
        const Separator separator(profile);
        const glm::vec4 in{float(v[0]), float(v[1]), float(v[2]), float(v[3])};
        printTone(lab ? separator.labAlphaToTone(in) : separator.rgbaToTone(in));
        return 0;
    }
    if (args.positional().size() != 1) throw UsageError("separate: expected one input");
    const std::string input = args.positional()[0];
    const std::string output = args.get("output");
    checkOutputPath(output, args.positional(), "--output", /*standardOutput=*/true);
    if (input != "-" && !fs::exists(input))
        throw InputError("separate: " + input + ": no such file or folder");
    const bool stack = fs::is_directory(input);
    const std::string kind = stack ? "slice stack" : vdbFormat(input);
    if (!stack && kind != "surface" && kind != "volume")
        throw InputError("separate: " + input + ": metamer:format is '" + kind +
                         "', expected a surface.vdb or a volume.vdb");

    const Separator separator(profile);
    RunReport::current().addInput(input);
    size_t mapped = 0;
    {
        StageTimer timer("separate");
        if (stack) {
            mapped = separateSliceStack(input, output, separator, args.outputCommandLine());
        } else if (kind == "surface") {
            SurfaceVolume volume = readSurfaceVolume(input);
            mapped = separateSurface(volume, separator);
            writeSurfaceVolume(output, volume, args.outputCommandLine());
        } else {
            mapped = separateVolumeFile(input, output, separator, args.outputCommandLine());
        }
    }
    RunReport::current().addOutput(output);
    RunReport::current().setCount("separated_voxels", mapped);
    logInfo("separate: " + std::to_string(mapped) + " voxels of the " + kind + " through " +
            separator.source() + " profile; wrote " + output);
    return 0;
}

} // namespace

ToolSpec separateTool() {
    ToolSpec t;
    t.name = "separate";
    t.summary = "RGBA → CMYKγ tonal values through a profile (surface, volume or slice stack)";
    t.synopsis =
        "[options] surface.vdb|volume.vdb|STACK/|- -o OUT | --lab L,a,b,alpha | --rgba r,g,b,a";
    t.description =
        "Converts sRGB to CIELAB D50 with lcms2 and applies the profile's lookup table to "
        "CIELAB and relative α (the paper's §5.4), giving C, M, Y, K, γ in 0..1. On a "
        "surface.vdb it maps each surface voxel once and adds the Float grids tone_c, tone_m, "
        "tone_y, tone_k, tone_gamma (later stages then skip the profile); on a volume.vdb it "
        "adds the same grids over the color grid's voxels and copies the other grids; on a "
        "slice stack (a folder with channels R, G, B, A) it writes a stack with the tone "
        "channels added. Tone grids or channels already present (raw tones from the scene key "
        "cmykg, written by voxelize) are kept where they hold a tone and filled only where "
        "they hold none (kNoTone, -1), as `metamer print` does. --lab and --rgba print the "
        "five values of one colour." +
        pipesParagraph();
    t.options = {
        {"output", 'o', "OUT", "Where to write (atomically): a .vdb, or a folder for a stack."},
        {"profile", 0, "PRINTER.icc",
         "The DeviceLink made by `metamer profile`; default: the profile shipped with Metamer "
         "(built from the virtual printer)."},
        {"lab", 0, "L,a,b,alpha", "Print the tones of one CIELAB D50 colour and relative α."},
        {"rgba", 0, "r,g,b,a", "Print the tones of one sRGB colour (0..1) and relative α."},
    };
    t.minPositional = 0;
    t.maxPositional = 1;
    t.run = runSeparate;
    return t;
}

static const ToolRegistration sRegistration(34, separateTool);

} // namespace cli
} // namespace metamer
