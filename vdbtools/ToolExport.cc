// metamer export: materials (slice stack or material.vdb) → a GrabCAD Voxel Print job (.gcvf or
// a folder of layer PNGs).
#include "Tools.h"

#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/core/RunReport.h>
#include <metamer/export/GcvfWriter.h>

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

namespace metamer {
namespace cli {

namespace {

namespace fs = std::filesystem;

bool endsWith(const std::string& s, const std::string& suffix) {
    return s.size() >= suffix.size() &&
           s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

/// Every option into GcvfOptions; the job's geometry comes from the printer the materials were
/// halftoned for (recorded in their metadata), else the default J750.
GcvfOptions optionsFrom(const Args& args, const std::string& output, const Printer& printer) {
    std::string format = endsWith(output, ".gcvf") ? "gcvf" : "png";
    if (args.has("format")) format = args.get("format");
    if (format != "gcvf" && format != "png")
        throw UsageError("--format " + format + ": expected gcvf or png");
    GcvfOptions o = gcvfSettings(args, format == "gcvf", printer);
    if (o.zip && (output.empty() || output.back() == '/'))
        throw UsageError("--format gcvf: -o " + output + " names a folder; give FILE.gcvf");
    if (args.has("dpi")) {
        const std::vector<double> d = args.numbers("dpi", 2);
        if (d[0] != std::floor(d[0]) || d[1] != std::floor(d[1]) || d[0] < 1 || d[1] < 1 ||
            d[0] > 10000 || d[1] > 10000)
            throw UsageError("--dpi " + args.get("dpi") + ": expected two whole numbers 1..10000");
        o.dpiX = int(d[0]);
        o.dpiY = int(d[1]);
    }
    if (args.has("background")) {
        const std::vector<double> c = args.numbers("background", 4);
        for (size_t i = 0; i < 4; ++i) {
            if (c[i] != std::floor(c[i]) || c[i] < 0 || c[i] > 255)
                throw UsageError("--background " + args.get("background") +
                                 ": expected R,G,B,A integers 0..255");
            o.background[i] = uint8_t(c[i]);
        }
    }
    if (args.has("min-slices")) {
        o.minSlices = args.integer("min-slices");
        if (o.minSlices < 0) throw UsageError("--min-slices must be 0 or more");
    }
    if (args.has("png-compression")) {
        o.pngCompression = args.integer("png-compression");
        if (o.pngCompression < 0 || o.pngCompression > 9)
            throw UsageError("--png-compression must be 0..9");
    }
    if (args.has("tolerance")) {
        o.matchTolerance = args.number("tolerance");
        if (!(o.matchTolerance >= 0 && o.matchTolerance <= 0.1))
            throw UsageError("--tolerance must be in [0, 0.1]");
    }
    o.commandLine = args.outputCommandLine();
    return o;
}

int runExport(const Args& args) {
    const std::string input = args.positional()[0];
    const std::string output = args.get("output");
    checkOutputPath(output, args.positional());
    std::unique_ptr<MaterialSliceReader> reader;
    {
        StageTimer timer("read");
        reader = std::make_unique<MaterialSliceReader>(input);
    }
    RunReport::current().addInput(input);
    const MaterialVolumeInfo& info = reader->info();
    const Printer printer = info.metadata.is_object() && info.metadata.contains("printer") &&
                                    info.metadata["printer"].is_object()
                                ? printerFromJson(info.metadata["printer"], input)
                                : defaultPrinter();
    GcvfOptions options = optionsFrom(args, output, printer);
    const GcvfPlan plan = planGcvf(info, options);
    if (plan.layers > plan.modelLayers)
        logInfo("export: the model has " + std::to_string(plan.modelLayers) +
                " layers; appending " + std::to_string(plan.layers - plan.modelLayers) +
                " empty layers on top (GrabCAD needs at least " +
                std::to_string(options.minSlices) + ")");
    if (plan.resampled.x || plan.resampled.y || plan.resampled.z) {
        logInfo(fmt::format("export: resampling {:.4g} x {:.4g} x {:.4g} mm voxels to the "
                            "printer's {:.4g} x {:.4g} x {:.4g} mm (nearest neighbour)",
                            info.voxelSize.x, info.voxelSize.y, info.voxelSize.z,
                            plan.targetVoxel.x, plan.targetVoxel.y, plan.targetVoxel.z));
    }

    const auto t0 = std::chrono::steady_clock::now();
    exportGcvf(*reader, output, options);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    auto& report = RunReport::current();
    report.addStageSeconds("export", seconds);
    report.addOutput(output);
    const uint64_t voxels = uint64_t(info.dims.x) * uint64_t(info.dims.y) * uint64_t(info.dims.z);
    report.setCount("bounding_box_voxels", voxels);
    report.setCount("layers", uint64_t(plan.layers));
    report.setCount("layer_width", uint64_t(plan.width));
    report.setCount("layer_height", uint64_t(plan.height));
    logInfo(fmt::format("export: {} layers of {} x {} pixels ({}); {}", plan.layers, plan.width,
                        plan.height, options.zip ? "gcvf" : "png folder",
                        stageTiming("export", seconds, double(voxels))));
    return 0;
}

} // namespace

ToolSpec exportTool() {
    ToolSpec t;
    t.name = "export";
    t.summary = "materials to a GrabCAD Voxel Print job (.gcvf or PNG layers)";
    t.synopsis = "[options] MATERIALS(DIR/|.vdb|-) -o JOB.gcvf|DIR/";
    t.description =
        "Turns a material volume (a material slice stack or a material.vdb, as written by "
        "metamer halftone) into a job for GrabCAD Voxel Print: one 8-bit RGBA PNG per printed "
        "layer (never palette), named slice_0.png, slice_1.png, ..., at the printer's "
        "resolution, with ConfigFile.xml (resolution, slice size and count, materials and their "
        "voxel counts) and manifest.json (the same mapping of colours to materials, and how the "
        "job was made). With --format gcvf (the default for -o *.gcvf) the files are zipped "
        "into one .gcvf; with --format png they are written into a folder.\n"
        "\n"
        "Layer 0 is the first printed (the build plate side, z = 0); image columns run along +x "
        "and image row 0 is the maximum y, so each image shows the layer as seen from above. "
        "Empty voxels get the background colour. Input voxels that differ from the printer's "
        "pitch (25.4/dpi mm in x and y, the layer thickness in z) by more than the tolerance "
        "are resampled by nearest neighbour; a 27 µm volume exported with --layer 14 writes "
        "most slices twice. Jobs shorter than --min-slices get empty layers on top. A layer "
        "that needs more than 6 materials is an error. Layers are encoded in parallel; the job "
        "appears only when complete." +
        pipesParagraph();
    t.options = {
        {"output", 'o', "JOB.gcvf|DIR/", "Where to write (atomically)."},
        {"format", 0, "gcvf|png",
         "A zipped .gcvf or a folder of PNG layers (default: gcvf if "
         "the output ends in .gcvf, else png)."},
        {"dpi", 0, "X,Y", "Printer resolution in dots per inch (default 600,300)."},
        {"background", 0, "R,G,B,A",
         "Colour of empty pixels, 0..255 (default 0,0,0,0); must "
         "differ from every material's colour."},
        {"min-slices", 0, "N",
         "Pad shorter jobs with empty layers on top (default 30, "
         "GrabCAD's minimum)."},
        {"tolerance", 0, "T",
         "Relative voxel-size difference below which voxels map 1:1 "
         "instead of being resampled (default 0.005)."},
        {"png-compression", 0, "N",
         "Layer PNG encoding: 1 (default) the fast run encoder; 0, 2..9 that zlib level."},
    };
    for (const auto& o : exportOptions())
        t.options.push_back(o);
    t.minPositional = 1;
    t.maxPositional = 1;
    t.run = runExport;
    return t;
}

static const ToolRegistration sRegistration(60, exportTool);

} // namespace cli
} // namespace metamer
