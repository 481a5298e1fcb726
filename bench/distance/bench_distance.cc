// Benchmark of the slice stream (distance and payload transfer, DESIGN §5 / §7); not a test.
//
// Voxelizes a scene at the J750 voxel, writes surface.vdb to a temporary file, and runs again
// as a fresh process on that file (so VmHWM counts only reading plus the distance stage), where
// it builds the SliceStream and pulls every slice into a consumer that only checksums it.
// Prints W, H, D, N, the seconds of each step, ns per bounding-box voxel of the distance part
// (surface pass + all slices, excluding voxelization and reading) and peak RSS against the
// target 64 B·W·H + 64 B·N + 300 MB.
//
//   bench_distance [--scene sphere|tall] [--size MM] [--height MM] [--threads N] [--keep FILE]
//     sphere: an icosphere of 5 levels, diameter --size (default 21.3 mm ≈ 10^8 voxels)
//     tall:   a cylinder of diameter --size (default 4 mm) and height --height (default 60 mm)
#include "../../tests/voxelize/VoxelizeTestUtil.h"

#include <metamer/core/Memory.h>
#include <metamer/io/SurfaceVolume.h>
#include <metamer/io/TextureSampler.h>
#include <metamer/slab/SliceStream.h>
#include <metamer/voxelize/Voxelize.h>

#include <tbb/global_control.h>

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <string>

using namespace metamer;

namespace {

double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

// CPU seconds of the whole process (all threads): on a shared machine, where other processes
// take turns on the cores, CPU time divided by the threads shows what dedicated cores would do.
double cpuNow() {
    timespec t{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

uint64_t rssBytes() {
    std::ifstream in("/proc/self/status");
    std::string key;
    uint64_t kb = 0;
    while (in >> key) {
        if (key == "VmRSS:") {
            in >> kb;
            return kb * 1024;
        }
        std::getline(in, key);
    }
    return 0;
}

MeshPart makeCylinder(double radius, double height, int sides) {
    MeshPart m;
    m.sourceFile = "cylinder";
    for (int s = 0; s < sides; ++s) {
        const double a = 2 * M_PI * s / sides;
        m.positions.push_back({radius * std::cos(a), radius * std::sin(a), 0.0});
        m.positions.push_back({radius * std::cos(a), radius * std::sin(a), height});
    }
    const unsigned bottom = unsigned(m.positions.size()), top = bottom + 1;
    m.positions.push_back({0, 0, 0});
    m.positions.push_back({0, 0, height});
    for (int s = 0; s < sides; ++s) {
        const unsigned a0 = unsigned(2 * s), a1 = a0 + 1;
        const unsigned b0 = unsigned(2 * ((s + 1) % sides)), b1 = b0 + 1;
        m.triangles.push_back({a0, b0, b1});
        m.triangles.push_back({a0, b1, a1});
        m.triangles.push_back({bottom, b0, a0});
        m.triangles.push_back({top, a1, b1});
    }
    return m;
}

int stream(const std::string& file, int threads) {
    const double t0 = now();
    SurfaceVolume v = readSurfaceVolume(file);
    const double tRead = now() - t0;
    const uint64_t rssInput = rssBytes();
    const double t1 = now(), c1 = cpuNow();
    SliceStream slices(v);
    const double tSurface = now() - t1, cSurface = cpuNow() - c1;
    // Only the object and solid grids are read from here on.
    v.surface.reset();
    v.color.reset();
    v.alpha.reset();
    uint64_t checksum = 0, owned = 0;
    Slice s;
    double tSlices = 0, cSlices = 0, tFirst = 0;
    for (;;) {
        const double w0 = now(), c0 = cpuNow();
        if (!slices.next(s)) break;
        tSlices += now() - w0;
        cSlices += cpuNow() - c0;
        if (tFirst == 0) tFirst = now() - t1;
        // The consumer: a checksum of every voxel's distance bits and payload.
        uint64_t h = 0;
        for (size_t c = 0; c < s.object.size(); ++c) {
            uint32_t d;
            std::memcpy(&d, &s.distance[c], 4);
            h += (uint64_t(d) ^ (uint64_t(s.payload[c]) << 32)) * (2 * c + 1);
            owned += s.object[c] != 0;
        }
        checksum = checksum * 1000003u + h;
    }
    const double W = v.dims.x, H = v.dims.y, D = v.dims.z, N = double(slices.payloads().size());
    const double box = W * H * D;
    const double peak = double(peakRssBytes());
    const double target = 64 * W * H + 64 * N + 300e6;
    std::printf("W H D            %d %d %d (%.3g bounding-box voxels)\n", v.dims.x, v.dims.y,
                v.dims.z, box);
    std::printf("N surface        %.0f   owned %.0f (%.1f %%)\n", N, double(owned),
                100.0 * double(owned) / box);
    std::printf("read             %.3f s\n", tRead);
    std::printf("surface pass     %.3f s\n", tSurface);
    std::printf("slices           %.3f s (in next(), the consumer's checksum excluded)   first "
                "slice after %.3f s\n",
                tSlices, tFirst);
    std::printf("distance total   %.3f s   %.2f ns per bounding-box voxel\n", tSurface + tSlices,
                1e9 * (tSurface + tSlices) / box);
    std::printf("slices only      %.2f ns per bounding-box voxel\n", 1e9 * tSlices / box);
    std::printf("CPU time         surface pass %.3f s, slices %.3f s: %.2f ns per bounding-box "
                "voxel / %d threads (what dedicated cores would take)\n",
                cSurface, cSlices, 1e9 * (cSurface + cSlices) / box / threads, threads);
    std::printf("RSS after read   %.1f MB\n", double(rssInput) / 1e6);
    std::printf("peak RSS         %.1f MB   target %.1f MB (64·W·H + 64·N + 300 MB)\n", peak / 1e6,
                target / 1e6);
    std::printf("checksum         %016llx\n", (unsigned long long)checksum);
    return 0;
}

} // namespace

int main(int argc, char** argv) {
    std::string scene = "sphere", keep, streamFile;
    double size = -1, height = 60;
    int threads = 2;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "bench_distance: %s needs a value\n", a.c_str());
                std::exit(2);
            }
            return argv[++i];
        };
        if (a == "--scene")
            scene = value();
        else if (a == "--size")
            size = std::stod(value());
        else if (a == "--height")
            height = std::stod(value());
        else if (a == "--threads")
            threads = std::stoi(value());
        else if (a == "--keep")
            keep = value();
        else if (a == "--stream")
            streamFile = value();
        else {
            std::fprintf(stderr, "bench_distance: unknown option %s\n", a.c_str());
            return 2;
        }
    }
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
    if (!streamFile.empty()) return stream(streamFile, threads);

    std::vector<VoxelizeObject> objects(1);
    objects[0].name = scene;
    objects[0].source = scene;
    if (scene == "sphere") {
        if (size < 0) size = 21.3;
        objects[0].mesh = test::makeSphere({0, 0, 0}, size / 2, 5);
    } else if (scene == "tall") {
        if (size < 0) size = 4;
        objects[0].mesh = makeCylinder(size / 2, height, 256);
    } else {
        std::fprintf(stderr, "bench_distance: unknown scene %s (sphere or tall)\n", scene.c_str());
        return 2;
    }
    objects[0].rgba = glm::vec4(0.8f, 0.3f, 0.2f, 0.7f);
    const double t0 = now();
    VoxelizeSettings settings;
    TextureSampler textures;
    std::string file =
        keep.empty() ? "/tmp/bench_distance_" + std::to_string(getpid()) + ".vdb" : keep;
    {
        const SurfaceVolume v = voxelize(objects, settings, textures);
        std::printf("voxelize         %.3f s (%s, %d threads)\n", now() - t0, scene.c_str(),
                    threads);
        writeSurfaceVolume(file, v, "bench_distance");
    }
    std::fflush(stdout);
    std::string self = "/proc/self/exe";
    const std::string threadText = std::to_string(threads);
    const int pid = fork();
    if (pid == 0) {
        execl(self.c_str(), argv[0], "--stream", file.c_str(), "--threads", threadText.c_str(),
              (char*)nullptr);
        std::perror("bench_distance: exec");
        std::_Exit(1);
    }
    int status = 0;
    waitpid(pid, &status, 0);
    if (keep.empty()) std::remove(file.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : 1;
}
