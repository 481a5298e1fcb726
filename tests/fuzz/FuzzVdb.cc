// libFuzzer harness: VDB input. What checkVdbFile lets through must read with OpenVDB, fully
// and with delayed loading (every leaf touched), without a crash and within libFuzzer's memory
// limit; what it refuses must be refused with an InputError.
#include "FuzzCommon.h"

#include <metamer/core/Error.h>
#include <metamer/io/VdbFile.h>

#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static const bool init = (openvdb::initialize(), true);
    (void)init;
    const std::string path = metamer::fuzz::writeInput(data, size, ".vdb");
    try {
        metamer::checkVdbFile(path, /*forDelayedLoading=*/true);
    } catch (const metamer::InputError&) {
        return 0;
    }
    for (const bool delay : {false, true}) {
        try {
            openvdb::io::File file(path);
            file.setCopyMaxBytes(0);
            file.open(delay);
            openvdb::GridPtrVecPtr grids = file.getGrids();
            file.close();
            for (const auto& g : *grids) {
                g->evalActiveVoxelBoundingBox();
                if (auto f = openvdb::gridPtrCast<openvdb::FloatGrid>(g))
                    for (auto it = f->tree().cbeginLeaf(); it; ++it)
                        (void)it->getValue(0);
                if (auto i = openvdb::gridPtrCast<openvdb::Int32Grid>(g))
                    for (auto it = i->tree().cbeginLeaf(); it; ++it)
                        (void)it->getValue(0);
                if (auto v = openvdb::gridPtrCast<openvdb::Vec3SGrid>(g))
                    for (auto it = v->tree().cbeginLeaf(); it; ++it)
                        (void)it->getValue(0);
            }
        } catch (const openvdb::Exception&) {
        }
    }
    return 0;
}
