// metamer info: what a VDB file holds — objects, grids, voxel counts, bounding box, memory.
#include "Tools.h"

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/core/RunReport.h>
#include <metamer/io/MeshReader.h>
#include <metamer/io/MeshSummary.h>
#include <metamer/io/VdbFile.h>

#include <openvdb/io/File.h>

#include <cstdio>
#include <filesystem>
#include <fmt/format.h>

namespace metamer {
namespace cli {

namespace {

int runInfo(const Args& args) {
    const std::string path = args.positional()[0];
    if (path != "-" && !std::filesystem::exists(path))
        throw InputError("info: " + path + ": no such file");
    RunReport::current().addInput(path);
    if (hasMeshExtension(path)) {
        // A mesh: what the voxelizer would get from it.
        const std::vector<MeshPart> parts = readMesh(path);
        std::fputs(formatMeshSummary(path, summarizeMesh(parts)).c_str(), stdout);
        return 0;
    }
    openvdb::initialize();
    openvdb::GridPtrVecPtr grids;
    openvdb::MetaMap::Ptr meta;
    checkVdbFile(path);
    try {
        openvdb::io::File file(inputPath(path));
        file.open(/*delayLoad=*/false);
        meta = file.getMetadata();
        grids = file.getGrids();
        file.close();
    } catch (const openvdb::Exception& e) {
        throw InputError("info: " + path +
                         ": cannot read it as an OpenVDB file; it is damaged, "
                         "truncated or not a VDB (OpenVDB: " +
                         excerpt(e.what(), 300) + ")");
    }
    std::string out = path + "\n";
    const auto format = meta->getMetadata<openvdb::StringMetadata>("metamer:format");
    if (format && format->value() == "surface") {
        const SurfaceVolume v = readSurfaceVolume(path);
        out += "format: Metamer surface.vdb\n" + volumeSummary(v);
        reportVolumeCounts(v);
    } else if (format) {
        out += "format: Metamer " + excerpt(format->value(), 80) + "\n";
    }
    if (const auto cmd = meta->getMetadata<openvdb::StringMetadata>("metamer:command_line"))
        out += "made by: " + excerpt(cmd->value(), 2000) + "\n";
    out += "grids:\n";
    uint64_t memory = 0;
    for (const auto& g : *grids) {
        const openvdb::CoordBBox box = g->evalActiveVoxelBoundingBox();
        const openvdb::Vec3d lo = g->indexToWorld(box.min().asVec3d() - openvdb::Vec3d(0.5));
        const openvdb::Vec3d hi = g->indexToWorld(box.max().asVec3d() + openvdb::Vec3d(0.5));
        out +=
            fmt::format("  {:<12} {:<6} {:>14} active voxels  index [{},{},{}]..[{},{},{}]  "
                        "world ({:.3f}, {:.3f}, {:.3f})..({:.3f}, {:.3f}, {:.3f}) mm  {:.1f} MB "
                        "in memory\n",
                        g->getName(), g->valueType(), g->activeVoxelCount(), box.min().x(),
                        box.min().y(), box.min().z(), box.max().x(), box.max().y(), box.max().z(),
                        lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z(), g->memUsage() / 1e6);
        memory += g->memUsage();
    }
    out += fmt::format("memory: {:.1f} MB for all grids\n", memory / 1e6);
    std::fputs(out.c_str(), stdout);
    return 0;
}

} // namespace

ToolSpec infoTool() {
    ToolSpec t;
    t.name = "info";
    t.summary = "describe a VDB file (objects, grids, voxels, memory) or a mesh file (bodies)";
    t.synopsis = "[options] FILE.vdb|-|MESH";
    t.description =
        "Prints, on standard output, the objects of a Metamer surface.vdb (ID, name, priority, "
        "owned and surface voxels), the print's size in mm and voxels, and for every grid of any "
        "OpenVDB file its type, active voxel count, bounding box in index space and in mm, and "
        "memory when loaded. Given a mesh file (OBJ, PLY, OFF, STL, glTF, 3MF, VRML: by "
        "extension), it lists the bodies the voxelizer would make objects of, each with "
        "its triangles, vertices, textures, textured triangles, distinct colours, whether any "
        "colour is translucent, and its bounding box in the file's units (3MF: mm)." +
        pipesParagraph();
    t.minPositional = 1;
    t.maxPositional = 1;
    t.run = runInfo;
    return t;
}

static const ToolRegistration sRegistration(90, infoTool);

} // namespace cli
} // namespace metamer
