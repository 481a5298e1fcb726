// Benchmark of the layered halftoner and of halftone + GrabCAD export (docs/design.md
// §"Performance model", issue 5's speed figure); not a test.
//
// Voxelizes an icosphere with raw "cmykg" tones at the J750 voxel (default diameter 21.3 mm,
// about 10^8 bounding-box voxels: half of the box outside, 45 % deep inside, 7 % within the
// near depth), builds the slice stream and keeps every slice in memory (not timed), then times
// on the same in-memory slices, as `metamer print` feeds them (HalftoneSlice::fromStream,
// payload tones, no copy):
//   1. halftone alone: LayeredHalftoner::process(z, z + 1) for every z, in order;
//   2. export alone (with --gcvf): GcvfWriter::writeSlice of the materials of 1 from all
//      threads, then finish() (a zipped .gcvf);
//   3. both as metamer print wires them (with --gcvf): a TBB pipeline whose serial in-order
//      stage halftones and whose parallel stage exports, each token carrying a material
//      buffer from a pool of 4.
// Each phase prints wall and CPU (user + sys) ns per bounding-box voxel; the peak RSS is
// printed for the kept slices and for what the timed phases add on top of them.
// With --output FILE.vdb|DIR the halftone phase also writes the materials through export's
// MaterialSliceWriter (the `metamer halftone` output), timed separately.
//
//   bench_halftone [--size MM] [--threads N] [--gamma G] [--gcvf FILE.gcvf] [--output PATH]
//                  [--repeat N]
//   (γ > 0.5, the default 0.7, makes every deep voxel draw a hash: the slow case)
#include "../../tests/voxelize/VoxelizeTestUtil.h"

#include <metamer/core/Memory.h>
#include <metamer/export/GcvfWriter.h>
#include <metamer/export/MaterialStack.h>
#include <metamer/halftone/HalftoneFeed.h>
#include <metamer/halftone/LayeredHalftoner.h>
#include <metamer/io/TextureSampler.h>
#include <metamer/slab/SliceStream.h>
#include <metamer/voxelize/Voxelize.h>

#include <sys/resource.h>
#include <tbb/concurrent_queue.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

using namespace metamer;

namespace {

double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

/// CPU seconds (user + sys) of the whole process so far.
double cpuSeconds() {
    struct rusage u {};
    getrusage(RUSAGE_SELF, &u);
    return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

/// Resident set size now, bytes (VmRSS).
double rssBytes() {
    std::ifstream f("/proc/self/status");
    std::string line;
    while (std::getline(f, line))
        if (line.rfind("VmRSS:", 0) == 0) return 1024.0 * std::atof(line.c_str() + 6);
    return 0;
}

/// Resets VmHWM to the current RSS (Linux ≥ 4.0), so the next peak covers what follows only.
void resetPeakRss() {
    std::ofstream f("/proc/self/clear_refs");
    f << "5";
}

struct Timing {
    double wall = 0, cpu = 0;
};

template <typename F> Timing timed(F&& f) {
    const double w0 = now(), c0 = cpuSeconds();
    f();
    return {now() - w0, cpuSeconds() - c0};
}

void printPhase(const char* name, const Timing& t, double voxels) {
    std::printf("  %-22s wall %6.2f s = %6.2f ns/voxel   cpu %6.2f s = %6.2f ns/voxel\n", name,
                t.wall, 1e9 * t.wall / voxels, t.cpu, 1e9 * t.cpu / voxels);
}

} // namespace

int main(int argc, char** argv) {
    double size = 21.3, gamma = 0.7;
    int threads = 2, repeat = 1;
    std::string output, gcvf;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string a = argv[i];
        if (a == "--size")
            size = std::atof(argv[i + 1]);
        else if (a == "--threads")
            threads = std::atoi(argv[i + 1]);
        else if (a == "--gamma")
            gamma = std::atof(argv[i + 1]);
        else if (a == "--output")
            output = argv[i + 1];
        else if (a == "--gcvf")
            gcvf = argv[i + 1];
        else if (a == "--repeat")
            repeat = std::max(1, std::atoi(argv[i + 1]));
        else {
            std::fprintf(stderr, "unknown option %s\n", a.c_str());
            return 2;
        }
    }
    if (argc % 2 == 0) {
        std::fprintf(stderr, "option %s lacks its value\n", argv[argc - 1]);
        return 2;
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
    const glm::ivec3 dims = volume.dims;
    const size_t n = size_t(dims.x) * size_t(dims.y);
    std::vector<Slice> slices(size_t(dims.z));
    for (Slice& s : slices)
        if (!stream.next(s)) {
            std::fprintf(stderr, "bench_halftone: the slice stream ended early\n");
            return 1;
        }
    const double prepare = now() - t0;
    const PayloadTable& payloads = stream.payloads();
    auto view = [&](int32_t z) {
        return HalftoneSlice::fromStream(slices[size_t(z)], payloads.tone);
    };
    const double voxels = double(n) * dims.z;
    std::printf("bench_halftone: %d x %d x %d = %.3g bounding-box voxels, %zu surface voxels, "
                "%d threads, gamma %.2f\n",
                dims.x, dims.y, dims.z, voxels, payloads.size(), threads, gamma);
    const double keptRss = rssBytes();
    std::printf("  voxelize + slice stream into memory %.2f s (not timed), RSS %.0f MB\n", prepare,
                keptRss / 1e6);

    MaterialVolumeInfo info;
    {
        const LayeredHalftoner probe(HalftoneOptions{}, defaultPrinter(), dims, volume.voxelSize);
        info = halftoneOutputInfo(probe, defaultPrinter(), dims, volume.voxelSize, volume.originMm);
    }

    std::vector<uint8_t> materials(n * size_t(dims.z));
    for (int rep = 0; rep < repeat; ++rep) {
        resetPeakRss();
        // 1. Halftone alone, in order, as the print stage's serial filter runs it.
        const Timing halftone = timed([&] {
            LayeredHalftoner ht(HalftoneOptions{}, defaultPrinter(), dims, volume.voxelSize);
            HalftoneFeed feed(ht, 0, dims.z, dims.z);
            // Feeding slice z halftones slice z − 1.
            for (int32_t z = 0; z < dims.z; ++z)
                feed.feed(view(z), materials.data() + n * size_t(std::max(z - 1, 0)));
            feed.finish(materials.data() + n * size_t(dims.z - 1));
        });
        // FNV-1a of every material byte: equal output of two builds is equal checksums.
        uint64_t checksum = 0xcbf29ce484222325ull;
        for (uint8_t m : materials)
            checksum = (checksum ^ m) * 0x100000001b3ull;
        std::printf(" run %d (materials checksum %016llx)\n", rep + 1,
                    static_cast<unsigned long long>(checksum));
        printPhase("halftone", halftone, voxels);
        if (!output.empty() && rep == 0) {
            const Timing out = timed([&] {
                MaterialSliceWriter writer(output, info, "bench_halftone");
                tbb::parallel_for(0, dims.z, [&](int32_t z) {
                    writer.writeSlice(z, materials.data() + n * size_t(z));
                });
                writer.finish();
            });
            printPhase(("output " + output).c_str(), out, voxels);
        }
        if (gcvf.empty()) continue;
        std::error_code ec;
        // 2. Export alone: the same material slices from all threads.
        std::filesystem::remove(gcvf, ec);
        const Timing exportOnly = timed([&] {
            GcvfWriter writer(gcvf, info, GcvfOptions{});
            tbb::parallel_for(0, dims.z, [&](int32_t z) {
                writer.writeSlice(z, materials.data() + n * size_t(z));
            });
            writer.finish();
        });
        printPhase("export (.gcvf)", exportOnly, voxels);
        const double gcvfBytes = double(std::filesystem::file_size(gcvf, ec));

        // 3. Both, wired as pipeline/print/Print.cc does: 4 tokens, each carrying a material
        // buffer from a pool of kTokens (the parallel export stage may be passed by any number
        // of later tokens, so a fixed ring of slots indexed by z could be lapped).
        std::filesystem::remove(gcvf, ec);
        constexpr int kTokens = 4;
        struct Material {
            int32_t z = -1;
            std::vector<uint8_t> voxels;
        };
        std::vector<std::unique_ptr<Material>> buffers(kTokens);
        tbb::concurrent_queue<Material*> pool;
        for (auto& b : buffers) {
            b = std::make_unique<Material>();
            b->voxels.resize(n);
            pool.push(b.get());
        }
        const Timing both = timed([&] {
            LayeredHalftoner ht(HalftoneOptions{}, defaultPrinter(), dims, volume.voxelSize);
            HalftoneFeed feed(ht, 0, dims.z, dims.z);
            GcvfWriter writer(gcvf, info, GcvfOptions{});
            int32_t nextZ = 0; // dims.z: the token that finishes the feed
            tbb::parallel_pipeline(
                kTokens,
                tbb::make_filter<void, int32_t>(tbb::filter_mode::serial_in_order,
                                                [&](tbb::flow_control& fc) -> int32_t {
                                                    if (nextZ <= dims.z) return nextZ++;
                                                    fc.stop();
                                                    return -1;
                                                }) &
                    tbb::make_filter<int32_t, Material*>(
                        tbb::filter_mode::serial_in_order,
                        [&](int32_t z) -> Material* {
                            Material* m = nullptr;
                            // Never empty: each live token holds at most one buffer.
                            if (!pool.try_pop(m)) {
                                std::fprintf(stderr, "bench_halftone: no free material buffer\n");
                                std::abort();
                            }
                            m->z = z < dims.z ? feed.feed(view(z), m->voxels.data())
                                              : feed.finish(m->voxels.data());
                            return m;
                        }) &
                    tbb::make_filter<Material*, void>(tbb::filter_mode::parallel, [&](Material* m) {
                        if (m->z >= 0) writer.writeSlice(m->z, m->voxels.data());
                        pool.push(m);
                    }));
            writer.finish();
        });
        printPhase("halftone + export", both, voxels);
        const double peak = double(peakRssBytes());
        std::printf("  .gcvf %.1f MB; peak RSS %.0f MB = %.0f MB of kept slices and materials + "
                    "%.0f MB for the work\n",
                    gcvfBytes / 1e6, peak / 1e6, (keptRss + double(materials.size())) / 1e6,
                    (peak - keptRss - double(materials.size())) / 1e6);
        std::filesystem::remove(gcvf, ec);
    }
    if (gcvf.empty()) std::printf("  peak RSS %.0f MB\n", peakRssBytes() / 1e6);
    return 0;
}
