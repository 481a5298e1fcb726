// metamer distance: surface.vdb → per-voxel distance to the own object's surface and the RGBA
// of the nearest surface voxel, as a volume.vdb or a slice stack.
#include "Tools.h"

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/core/RunReport.h>
#include <metamer/slab/DistanceOutput.h>

#include <fmt/format.h>

namespace metamer {
namespace cli {

namespace {

int runDistance(const Args& args) {
    const std::string input = args.positional()[0];
    const std::string output = args.get("output");
    checkOutputPath(output, args.positional(), "--output", /*standardOutput=*/true);
    SliceStreamOptions options;
    if (args.has("slices"))
        std::tie(options.zBegin, options.zEnd) = parseSliceRange(args.get("slices"));
    const bool toStack = isFolderOutput(output, ".vdb");
    RunReport::current().addInput(input);

    DistanceOutputResult r;
    try {
        r = writeDistances(input, output, toStack, options, args.outputCommandLine());
    } catch (const InputError& e) {
        throw InputError(std::string("distance: ") + e.what());
    }

    auto& report = RunReport::current();
    report.addStageSeconds("read", r.readSeconds);
    report.addStageSeconds("distance", r.distanceSeconds);
    report.addStageSeconds("write", r.outputSeconds);
    report.addOutput(output);
    report.setCount("slices", uint64_t(r.zEnd - r.zBegin));
    report.setCount("bounding_box_voxels", r.boundingBoxVoxels());
    report.setCount("owned_voxels", r.ownedVoxels);
    report.setCount("surface_voxels", r.surfaceVoxels);
    report.setCount("slice_stream_memory_bytes", r.streamMemoryBytes);
    if (!toStack) report.setCount("volume_vdb_memory_bytes", r.volumeMemoryBytes);
    logInfo("distance: " + std::to_string(r.zEnd - r.zBegin) + " slices, " +
            std::to_string(r.ownedVoxels) + " owned voxels, " + std::to_string(r.surfaceVoxels) +
            " surface voxels; " +
            stageTiming("distance", r.distanceSeconds, r.boundingBoxVoxels()) + ", " +
            fmt::format("{:.2f} s output", r.outputSeconds));
    return 0;
}

} // namespace

ToolSpec distanceTool() {
    ToolSpec t;
    t.name = "distance";
    t.summary = "distance to the own object's surface and RGBA transfer, slice by slice";
    t.synopsis = "[options] surface.vdb|- -o volume.vdb|DIR/|-";
    t.description =
        "Streams the print slice by slice in ascending z (the paper's §4.1): every owned voxel "
        "gets the exact Euclidean distance in mm to the nearest surface voxel of its own object "
        "(anisotropic voxels), and the RGBA of that surface voxel (a discrete Voronoi transfer).\n"
        "\n"
        "With -o FILE.vdb, writes grids distance (Float, mm), object (Int32), color (Vec3s) and "
        "alpha (Float) on every owned voxel; that file holds the whole volume in memory while it "
        "is built. With -o DIR/ (a trailing slash or an existing folder), writes a slice stack: "
        "manifest.json and one OpenEXR per slice with channels object (uint32), distance, R, G, "
        "B, A, in bounded memory." +
        pipesParagraph();
    t.options = {
        {"output", 'o', "FILE.vdb|DIR/", "Where to write (atomically)."},
        {"slices", 0, "A:B",
         "Only slices A to B-1 (either may be left out); the values equal "
         "those of the same slices of a full run."},
    };
    t.minPositional = 1;
    t.maxPositional = 1;
    t.run = runDistance;
    return t;
}

static const ToolRegistration sRegistration(20, distanceTool);

} // namespace cli
} // namespace metamer
