// metamer halftone: tonal values per voxel (a surface with tone grids, a volume or a slice
// stack) → one material per voxel (material.vdb or a material slice stack).
#include "Tools.h"

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/core/Progress.h>
#include <metamer/core/RunReport.h>
#include <metamer/export/MaterialStack.h>
#include <metamer/halftone/HalftoneFeed.h>
#include <metamer/halftone/HalftoneInput.h>
#include <metamer/halftone/LayeredHalftoner.h>

#include <fmt/format.h>

#include <chrono>
#include <cmath>

namespace metamer {
namespace cli {

namespace {

int halftone(const Args& args) {
    // Phase 1: options, printer and output path, before any work.
    const std::string input = args.positional()[0];
    const std::string output = args.get("output");
    checkOutputPath(output, args.positional(), "--output", /*standardOutput=*/true);
    isFolderOutput(output, ".vdb"); // a FILE.vdb or a DIR/, nothing else
    const HalftoneOptions options = halftoneSettings(args);
    const Printer printer = printerSettings(args);
    int32_t first = 0, last = INT32_MAX;
    if (args.has("slices")) std::tie(first, last) = parseSliceRange(args.get("slices"));
    const bool preview = args.has("preview-grids");

    // Phase 2: open the input over the slices the feed needs (HalftoneFeed.h): from the
    // restart band of the first slice to the last one's look-ahead.
    const int32_t feedBegin = first - first % options.restartSlices;
    const int32_t feedEnd = last == INT32_MAX ? INT32_MAX : last + 1;
    std::unique_ptr<HalftoneInput> in;
    {
        StageTimer timer("read");
        in = std::make_unique<HalftoneInput>(input, feedBegin, feedEnd);
    }
    RunReport::current().addInput(input);
    const glm::ivec3 dims = in->dims();
    if (first >= dims.z)
        throw InputError("halftone: --slices starts at " + std::to_string(first) + ", but " +
                         input + " has " + std::to_string(dims.z) + " slices");
    last = std::min(last, dims.z);
    bool otherVoxel = false;
    for (int a = 0; a < 3; ++a)
        otherVoxel |=
            std::abs(in->voxelSize()[a] - printer.voxelSize[a]) > 1e-6 * printer.voxelSize[a];
    if (otherVoxel)
        logWarning("halftone: " + input + " has voxels of " + std::to_string(in->voxelSize().x) +
                   " × " + std::to_string(in->voxelSize().y) + " × " +
                   std::to_string(in->voxelSize().z) + " mm, not the printer's");
    LayeredHalftoner ht(options, printer, dims, in->voxelSize());
    HalftoneFeed feed(ht, first, last, dims.z);
    MaterialVolumeInfo info =
        halftoneOutputInfo(ht, printer, dims, in->voxelSize(), in->originMm());
    info.metadata["input"] = input;
    MaterialSliceWriter writer(output, info, args.outputCommandLine(), preview, first, last);

    const size_t n = size_t(dims.x) * size_t(dims.y);
    std::vector<uint8_t> material(n);
    double halftoneSeconds = 0, readSeconds = 0, writeSeconds = 0;
    using Clock = std::chrono::steady_clock;
    auto seconds = [](Clock::time_point a, Clock::time_point b) {
        return std::chrono::duration<double>(b - a).count();
    };
    Progress progress("halftone", uint64_t(feed.end() - feed.begin()));
    // Two buffer slots: the slice being read and the one before it, which the feed halftones.
    for (int32_t z = feed.begin(); z <= feed.end(); ++z) {
        const auto t0 = Clock::now();
        HalftoneSlice slice;
        if (z < feed.end()) slice = in->read(z, z & 1);
        const auto t1 = Clock::now();
        int32_t done = -1;
        try {
            done =
                z < feed.end() ? feed.feed(slice, material.data()) : feed.finish(material.data());
        } catch (const MissingTonesError& e) {
            throw MissingTonesError(std::string(e.what()) + " (in " + input + ")");
        } catch (const InputError& e) {
            throw InputError(std::string(e.what()) + " (in " + input + ")");
        }
        const auto t2 = Clock::now();
        if (done >= 0) writer.writeSlice(done, material.data());
        readSeconds += seconds(t0, t1);
        halftoneSeconds += seconds(t1, t2);
        writeSeconds += seconds(t2, Clock::now());
        if (z < feed.end()) progress.advance();
    }
    progress.finish();
    const auto t3 = Clock::now();
    writer.finish();
    writeSeconds += seconds(t3, Clock::now());

    auto& report = RunReport::current();
    report.addStageSeconds("input", readSeconds);
    report.addStageSeconds("halftone", halftoneSeconds);
    report.addStageSeconds("write", writeSeconds);
    report.addOutput(output);
    const uint64_t voxels = uint64_t(n) * uint64_t(last - first);
    report.setCount("slices", uint64_t(last - first));
    report.setCount("bounding_box_voxels", voxels);
    logInfo(fmt::format("halftone: {} slices from a {}; {}, {:.2f} s input, {:.2f} s output",
                        last - first, in->kind(),
                        stageTiming("halftone", halftoneSeconds, double(voxels)), readSeconds,
                        writeSeconds));
    return 0;
}

int runHalftone(const Args& args) {
    try {
        return halftone(args);
    } catch (const MissingTonesError& e) {
        throw MissingTonesError(std::string(e.what()) +
                                "; run metamer separate on the surface first, or give the "
                                "scene's objects raw \"cmykg\" tones");
    }
}

} // namespace

ToolSpec halftoneTool() {
    ToolSpec t;
    t.name = "halftone";
    t.summary = "layered halftoning and white-to-clear: tonal values to one material per voxel";
    t.synopsis = "[options] surface.vdb|volume.vdb|STACK/|- -o material.vdb|DIR/|-";
    t.description =
        "Turns tonal values C, M, Y, K, gamma into one printer material per voxel (the paper's "
        "section 4.2). Voxels closer to their object's surface than --near-depth are halftoned "
        "by vector error diffusion within layers of equal distance to the surface (layers one "
        "largest voxel step thick; error only to not-yet-visited neighbours of the same layer "
        "and object, in the slice and the next one, weighted by physical offset); deeper voxels "
        "are white. Every white voxel then becomes clear with probability tau(gamma, d) of the "
        "paper's eq. 3, from a hash of (x, y, z, --seed). docs/halftone.md has the details.\n"
        "\n"
        "The input is a surface.vdb with tone grids (from metamer separate, or raw \"cmykg\" "
        "tones in the scene), streamed slice by slice; a volume.vdb with grids distance, object "
        "and tone_c ... tone_gamma; or a slice-stack folder with those channels. With -o "
        "FILE.vdb, writes an Int32 grid material (0 empty, then the printer's materials in "
        "order; the J750 default: 1 C, 2 M, 3 Y, 4 K, 5 W, 6 T); otherwise a material slice "
        "stack of RGBA PNGs. The settings are recorded in the output's metadata.\n"
        "\n"
        "The error diffusion restarts every 32 slices, so any --slices range gives exactly the "
        "same slices as a full run, for any --threads." +
        pipesParagraph();
    t.options = {
        {"output", 'o', "FILE.vdb|DIR/", "Where to write (atomically)."},
        {"preview-grids", 0, "",
         "Also write Float density and Vec3s color grids (material.vdb "
         "only) that Blender and Houdini show without setup."},
    };
    for (const auto& o : halftoneOptions())
        t.options.push_back(o);
    t.options.push_back(slicesOption());
    t.minPositional = 1;
    t.maxPositional = 1;
    t.run = runHalftone;
    return t;
}

static const ToolRegistration sRegistration(50, halftoneTool);

} // namespace cli
} // namespace metamer
