// bench_export: streams a synthetic halftoned volume (an ellipsoid: white/clear core, a random
// C/M/Y/K/W shell 0.5 mm deep, empty outside) through GcvfWriter (.gcvf) or MaterialSliceWriter
// (slice stack, material.vdb), slices from all threads as `metamer print` would, and prints ns
// per bounding-box voxel and peak RSS.
//
//   bench_export [--size W,H,D] [--threads N] [--format gcvf|png|stack|vdb] [--out PATH]
//                [--png-compression N]
#include <metamer/export/GcvfWriter.h>
#include <metamer/export/MaterialStack.h>

#include <sys/resource.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

/// Material of voxel (x, y, z): ellipsoid inside the box, shell of random colours.
void makeSlice(int32_t z, int W, int H, int D, std::vector<uint8_t>& out) {
    const double cz = (z + 0.5) / D * 2 - 1;
    for (int y = 0; y < H; ++y) {
        const double cy = (y + 0.5) / H * 2 - 1;
        for (int x = 0; x < W; ++x) {
            const double cx = (x + 0.5) / W * 2 - 1;
            const double r2 = cx * cx + cy * cy + cz * cz;
            uint8_t m = 0;
            if (r2 < 1.0) {
                if (r2 > 0.9) {
                    const uint64_t h = uint64_t(x) * 0x9E3779B97F4A7C15ull ^
                                       uint64_t(y) * 0xC2B2AE3D27D4EB4Full ^
                                       uint64_t(z) * 0x165667B19E3779F9ull;
                    m = uint8_t(1 + ((h ^ (h >> 29)) * 0xBF58476D1CE4E5B9ull >> 61) % 5);
                } else {
                    m = (x / 64 + y / 64) % 2 ? 5 : 6; // white / clear core
                }
            }
            out[size_t(y) * size_t(W) + size_t(x)] = m;
        }
    }
}

double peakRssMb() {
    struct rusage u {};
    getrusage(RUSAGE_SELF, &u);
    return u.ru_maxrss / 1024.0;
}

} // namespace

int main(int argc, char** argv) {
    int W = 1000, H = 500, D = 200, threads = 2, compression = 1;
    std::string format = "gcvf", out = "bench_export_out";
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string a = argv[i], v = argv[i + 1];
        if (a == "--size")
            std::sscanf(v.c_str(), "%d,%d,%d", &W, &H, &D);
        else if (a == "--threads")
            threads = std::atoi(v.c_str());
        else if (a == "--format")
            format = v;
        else if (a == "--out")
            out = v;
        else if (a == "--png-compression")
            compression = std::atoi(v.c_str());
        else {
            std::fprintf(stderr, "bench_export: unknown option %s\n", a.c_str());
            return 2;
        }
    }
    tbb::global_control control(tbb::global_control::max_allowed_parallelism, size_t(threads));
    metamer::MaterialVolumeInfo info;
    info.dims = {W, H, D};
    info.voxelSize = {25.4 / 600, 25.4 / 300, 0.027};
    info.materials = {{"C", {0, 255, 255, 255}},   {"M", {255, 0, 255, 255}},
                      {"Y", {255, 255, 0, 255}},   {"K", {0, 0, 0, 255}},
                      {"W", {255, 255, 255, 255}}, {"T", {255, 255, 255, 64}}};
    const double voxels = double(W) * H * D;

    // The slice generator alone, to subtract from the timing.
    auto t0 = Clock::now();
    tbb::parallel_for(0, D, [&](int z) {
        thread_local std::vector<uint8_t> s;
        s.resize(size_t(W) * H);
        makeSlice(z, W, H, D, s);
    });
    const double generate = std::chrono::duration<double>(Clock::now() - t0).count();

    std::error_code ec;
    std::filesystem::remove_all(out, ec);
    t0 = Clock::now();
    auto run = [&](auto& writer) {
        tbb::parallel_for(0, D, [&](int z) {
            thread_local std::vector<uint8_t> s;
            s.resize(size_t(W) * H);
            makeSlice(z, W, H, D, s);
            writer.writeSlice(z, s.data());
        });
        writer.finish();
    };
    if (format == "gcvf" || format == "png") {
        metamer::GcvfOptions o;
        o.zip = format == "gcvf";
        o.pngCompression = compression;
        metamer::GcvfWriter w(out, info, o);
        run(w);
    } else {
        metamer::MaterialSliceWriter w(format == "vdb" ? out + ".vdb" : out, info, "bench");
        run(w);
    }
    const double total = std::chrono::duration<double>(Clock::now() - t0).count();
    std::printf("bench_export: %s, %d x %d x %d = %.3g voxels, %d threads\n", format.c_str(), W, H,
                D, voxels, threads);
    std::printf("  generate %.3f s, generate+write %.3f s\n", generate, total);
    std::printf("  write: %.2f ns per bounding-box voxel (%.2f with generation)\n",
                1e9 * (total - generate) / voxels, 1e9 * total / voxels);
    std::printf("  peak RSS %.0f MB\n", peakRssMb());
    std::filesystem::remove_all(out, ec);
    std::filesystem::remove_all(out + ".vdb", ec);
    return 0;
}
