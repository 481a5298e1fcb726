// Benchmark of the layered halftoner (DESIGN §7); not a test.
//
// Voxelizes an icosphere with raw "cmykg" tones at the J750 voxel (default diameter 21.3 mm,
// about 10^8 bounding-box voxels), builds the slice stream, then pulls every slice and
// halftones it as `metamer halftone` and `metamer print` do (payload tones, no copy). With
// --output FILE.vdb|DIR it also writes the materials through export's MaterialSliceWriter.
// Prints ns per bounding-box voxel of the halftone step alone and with the output, and the
// peak RSS.
//
//   bench_halftone [--size MM] [--threads N] [--gamma G] [--output PATH]
//   (γ > 0.5, the default 0.7, makes every deep voxel draw a hash: the slow case)
#include "../../tests/voxelize/VoxelizeTestUtil.h"

#include <metamer/core/Memory.h>
#include <metamer/export/MaterialStack.h>
#include <metamer/halftone/LayeredHalftoner.h>
#include <metamer/io/TextureSampler.h>
#include <metamer/slab/SliceStream.h>
#include <metamer/voxelize/Voxelize.h>

#include <tbb/global_control.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

using namespace metamer;

namespace {

double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

} // namespace

int main(int argc, char** argv) {
    double size = 21.3, gamma = 0.7;
    int threads = 2;
    std::string output;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string a = argv[i];
        if (a == "--size") size = std::atof(argv[i + 1]);
        else if (a == "--threads") threads = std::atoi(argv[i + 1]);
        else if (a == "--gamma") gamma = std::atof(argv[i + 1]);
        else if (a == "--output") output = argv[i + 1];
        else {
            std::fprintf(stderr, "unknown option %s\n", a.c_str());
            return 2;
        }
    }
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));

    double t0 = now();
    std::vector<VoxelizeObject> objects(1);
    objects[0].name = objects[0].source = "sphere";
    objects[0].mesh = test::makeSphere({0, 0, 0}, size / 2, 5);
    objects[0].cmykg = std::array<float, 5>{0.3f, 0.2f, 0.1f, 0.05f, float(gamma)};
    VoxelizeSettings settings;
    TextureSampler textures;
    const SurfaceVolume volume = voxelize(objects, settings, textures);
    SliceStream stream(volume);
    const double prepare = now() - t0;
    const glm::ivec3 dims = volume.dims;
    const size_t n = size_t(dims.x) * size_t(dims.y);

    LayeredHalftoner ht(HalftoneOptions{}, defaultPrinter(), dims, volume.voxelSize);
    std::unique_ptr<MaterialSliceWriter> writer;
    if (!output.empty()) {
        MaterialVolumeInfo info;
        info.dims = dims;
        info.voxelSize = volume.voxelSize;
        info.originMm = volume.originMm;
        for (const auto& m : defaultPrinter().materials) info.materials.push_back({m.name, m.rgba});
        info.metadata = ht.metadata();
        writer = std::make_unique<MaterialSliceWriter>(output, info, "bench_halftone");
    }
    Slice slices[2];
    std::vector<uint8_t> material(n);
    double streamSeconds = 0, halftoneSeconds = 0, writeSeconds = 0;
    uint64_t coloured = 0;
    int k = 0;
    t0 = now();
    bool have = stream.next(slices[k]);
    streamSeconds += now() - t0;
    while (have) {
        t0 = now();
        const bool more = stream.next(slices[1 - k]);
        const double t1 = now();
        const HalftoneSlice cur = HalftoneSlice::fromStream(slices[k], stream.payloads());
        const HalftoneSlice next = more ? HalftoneSlice::fromStream(slices[1 - k], stream.payloads())
                                        : HalftoneSlice{};
        ht.process(cur, more ? &next : nullptr, material.data());
        const double t2 = now();
        if (writer) writer->writeSlice(cur.z, material.data());
        const double t3 = now();
        for (size_t i = 0; i < n; i += 97) coloured += material[i] >= 1 && material[i] <= 4;
        streamSeconds += t1 - t0;
        halftoneSeconds += t2 - t1;
        writeSeconds += t3 - t2;
        have = more;
        k = 1 - k;
    }
    if (writer) {
        t0 = now();
        writer->finish();
        writeSeconds += now() - t0;
    }
    const double voxels = double(n) * dims.z;
    std::printf("bench_halftone: %d x %d x %d = %.3g bounding-box voxels, %zu surface voxels, "
                "%d threads, gamma %.2f\n",
                dims.x, dims.y, dims.z, voxels, stream.payloads().size(), threads, gamma);
    std::printf("  voxelize + surface pass %.2f s, slice stream %.2f s (not counted)\n", prepare,
                streamSeconds);
    std::printf("  halftone %.2f s = %.2f ns per bounding-box voxel\n", halftoneSeconds,
                1e9 * halftoneSeconds / voxels);
    if (writer)
        std::printf("  output %.2f s; halftone + output = %.2f ns per bounding-box voxel (%s)\n",
                    writeSeconds, 1e9 * (halftoneSeconds + writeSeconds) / voxels, output.c_str());
    std::printf("  peak RSS %.0f MB (sampled coloured voxels %llu)\n", peakRssBytes() / 1e6,
                static_cast<unsigned long long>(coloured));
    return 0;
}
