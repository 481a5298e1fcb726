// metamer voxelize: meshes with RGBA → surface.vdb.
#include "Cli.h"
#include "Tools.h"

#include <metamer/core/Log.h>
#include <metamer/core/RunReport.h>
#include <metamer/io/TextureSampler.h>
#include <metamer/voxelize/SceneObjects.h>
#include <metamer/voxelize/Voxelize.h>

#include <cstdio>

namespace metamer {
namespace cli {

namespace {

int runVoxelizeJob(const Args& args) {
    // Phase 1: everything the command line says is checked before any work starts.
    const std::string output = args.get("output");
    checkOutputPath(output, args.positional(), "--output", /*standardOutput=*/true);
    SceneOverrides overrides = sceneOverrides(args);
    const Scene scene = sceneFromInputs(args.positional());
    std::vector<std::string> meshes;
    for (const auto& o : scene.objects)
        meshes.push_back(o.mesh);
    checkOutputPath(output, meshes, "--output", /*standardOutput=*/true);

    // Phase 2: the work.
    LoadedScene loaded;
    {
        StageTimer timer("read");
        loaded = loadScene(scene, overrides);
    }
    for (const auto& in : loaded.inputs)
        RunReport::current().addInput(in);
    VoxelizeSettings settings;
    settings.voxelSize = loaded.voxel;
    const VoxelizePlan plan = planVoxelization(loaded.objects, settings);
    logVerbose(planSummary(plan, settings.voxelSize));

    TextureSampler textures;
    SurfaceVolume volume = voxelize(loaded.objects, settings, textures);
    {
        StageTimer timer("write");
        writeSurfaceVolume(output, volume, args.outputCommandLine());
    }
    RunReport::current().addOutput(output);
    reportVolumeCounts(volume);
    if (verbosity() >= Verbosity::Normal) std::fputs(volumeSummary(volume).c_str(), stderr);
    return 0;
}

int runVoxelize(const Args& args) {
    return withMemoryRemedy([&] { return runVoxelizeJob(args); });
}

} // namespace

ToolSpec voxelizeTool() {
    ToolSpec t;
    t.name = "voxelize";
    t.summary = "turn meshes with RGBA into a sparse surface.vdb";
    t.synopsis = "[options] MESH...|SCENE.json -o surface.vdb|-";
    t.description =
        "Reads meshes (OBJ+MTL, PLY, OFF, STL, glTF 2.0) or a JSON scene file, classifies every "
        "voxel centre inside or outside each object, resolves overlaps by priority (higher wins; "
        "by default the smaller bounding box), marks surface voxels (owned voxels with a face "
        "neighbour outside the owner's solid) and gives each the RGBA of the nearest point of its "
        "object's surface: texture, material colour, vertex and face colours, then the scene's "
        "overrides and shader. RGB is sRGB, A is translucency (1 = most opaque).\n"
        "\n"
        "The output holds OpenVDB grids object (Int32), surface (Bool), color (Vec3s), alpha "
        "(Float) and solid.<ID> (Bool) for objects partly owned by others, with a transform in "
        "millimetres; vdb_print and vdb_view open it. Several mesh files are several objects. "
        "Meshes that are not closed are repaired (holes capped) with a warning." +
        pipesParagraph();
    t.options = {
        {"output", 'o', "FILE.vdb", "The surface.vdb to write (written atomically)."},
    };
    for (const auto& o : sceneOptions())
        t.options.push_back(o);
    t.minPositional = 1;
    t.maxPositional = SIZE_MAX;
    t.run = runVoxelize;
    return t;
}

static const ToolRegistration sRegistration(10, voxelizeTool);

} // namespace cli
} // namespace metamer
