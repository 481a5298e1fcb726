// Benchmark of the slice stream (distance and payload transfer, docs/design.md); not a test.
//
// Voxelizes a scene at the J750 voxel, writes surface.vdb to a temporary file, and runs again
// as a fresh process on that file (so VmHWM counts only reading plus the distance stage), where
// it builds the SliceStream and pulls every slice into a consumer that only checksums it.
// Prints W, H, D, N, the seconds of each step, ns per bounding-box voxel of the distance part
// (surface pass + all slices, excluding voxelization and reading) and peak RSS against the
// target 64 B·W·H + 64 B·N + 300 MB.
//
//   bench_distance [--scene sphere|tall|nested] [--size MM] [--height MM] [--threads N]
//                  [--keep FILE] [--in-memory]
//     sphere: an icosphere of 5 levels, diameter --size (default 21.3 mm ≈ 10^8 voxels)
//     tall:   a cylinder of diameter --size (default 4 mm) and height --height (default 60 mm)
//     nested: 12 parts in a --size cube (default 21 mm ≈ 10^8 voxels): nested spheres and
//             boxes, inner ones of higher priority, plus overlapping pairs off centre
//   The stream reads the file grid by grid (SliceStream(path)); --in-memory reads the whole
//   surface.vdb first (readSurfaceVolume) and streams from memory, for comparison.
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
#include <memory>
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

// 12 parts in a cube of side `size` centred at 0: alternately spheres and boxes nested inside
// each other (each inner one of higher priority, so the outer ones' solids are partly owned
// by others), and two overlapping spheres off centre in the outermost box.
std::vector<VoxelizeObject> nestedScene(double size) {
    std::vector<VoxelizeObject> objects;
    auto add = [&](const std::string& name, MeshPart mesh, int priority) {
        VoxelizeObject o;
        o.name = name;
        o.source = name;
        o.mesh = std::move(mesh);
        o.priority = priority;
        const float t = float(objects.size()) / 12.0f;
        o.rgba = glm::vec4(t, 1.0f - t, 0.5f, 0.3f + 0.5f * t);
        objects.push_back(std::move(o));
    };
    double half = size / 2;
    for (int k = 0; k < 10; ++k) {
        if (k % 2 == 0)
            add("box" + std::to_string(k), test::makeBox(glm::dvec3(-half), glm::dvec3(half)), k);
        else
            add("sphere" + std::to_string(k), test::makeSphere({0, 0, 0}, half, 4), k);
        half *= k % 2 == 0 ? 0.97 : 0.62; // a sphere in a box nearly touches it; a box in a
                                          // sphere fits inside it (1/√3 ≈ 0.58)
    }
    const double h = size / 2;
    add("left", test::makeSphere({-0.62 * h, -0.62 * h, 0.55 * h}, 0.3 * h, 4), 20);
    add("right", test::makeSphere({-0.45 * h, -0.62 * h, 0.55 * h}, 0.3 * h, 4), 21);
    return objects;
}

int stream(const std::string& file, int threads, bool inMemory) {
    double t0 = now(), c0 = cpuNow();
    std::unique_ptr<SliceStream> owner;
    double tRead = 0;
    if (inMemory) {
        auto v = std::make_unique<SurfaceVolume>(readSurfaceVolume(file));
        tRead = now() - t0;
        t0 = now();
        c0 = cpuNow();
        owner = std::make_unique<SliceStream>(*v);
    } else {
        owner = std::make_unique<SliceStream>(file);
        tRead = owner->readSeconds();
        // The stream reads inside its constructor and reports only the wall time of that;
        // its CPU time is counted with the surface pass below (an upper bound for the pass).
    }
    SliceStream& slices = *owner;
    const double tSurface = now() - t0 - (inMemory ? 0 : tRead);
    const double cSurface = cpuNow() - c0; // from a file: reading included
    const uint64_t rssInput = rssBytes();
    const SurfaceVolume& v = slices.volume();
    const double t1 = now() - tSurface;
    uint64_t checksum = 0, owned = 0;
    Slice s;
    double tSlices = 0, cSlices = 0, tFirst = 0;
    for (;;) {
        const double w0 = now(), cs = cpuNow();
        if (!slices.next(s)) break;
        tSlices += now() - w0;
        cSlices += cpuNow() - cs;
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
    std::printf("read             %.3f s (%s)\n", tRead,
                inMemory ? "readSurfaceVolume, all grids" : "grid by grid, inside the stream");
    std::printf("surface pass     %.3f s\n", tSurface);
    std::printf("slices           %.3f s (in next(), the consumer's checksum excluded)   first "
                "slice after %.3f s\n",
                tSlices, tFirst);
    std::printf("distance total   %.3f s   %.2f ns per bounding-box voxel\n", tSurface + tSlices,
                1e9 * (tSurface + tSlices) / box);
    std::printf("slices only      %.2f ns per bounding-box voxel\n", 1e9 * tSlices / box);
    std::printf("CPU time         surface pass %.3f s%s, slices %.3f s: %.2f ns per bounding-box "
                "voxel / %d threads (what dedicated cores would take); slices alone %.2f\n",
                cSurface, inMemory ? "" : " (reading included)", cSlices,
                1e9 * (cSurface + cSlices) / box / threads, threads, 1e9 * cSlices / box / threads);
    std::printf("RSS after build  %.1f MB   stream holds %.1f MB\n", double(rssInput) / 1e6,
                double(slices.memoryBytes()) / 1e6);
    std::printf("peak RSS         %.1f MB   target %.1f MB (64·W·H + 64·N + 300 MB)\n", peak / 1e6,
                target / 1e6);
    std::printf("checksum         %016llx\n", (unsigned long long)checksum);
    return 0;
}

} // namespace

int main(int argc, char** argv) {
    std::string scene = "sphere", keep, streamFile;
    bool inMemory = false;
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
        else if (a == "--in-memory")
            inMemory = true;
        else {
            std::fprintf(stderr, "bench_distance: unknown option %s\n", a.c_str());
            return 2;
        }
    }
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
    if (!streamFile.empty()) return stream(streamFile, threads, inMemory);

    std::vector<VoxelizeObject> objects(1);
    objects[0].name = scene;
    objects[0].source = scene;
    if (scene == "sphere") {
        if (size < 0) size = 21.3;
        objects[0].mesh = test::makeSphere({0, 0, 0}, size / 2, 5);
    } else if (scene == "tall") {
        if (size < 0) size = 4;
        objects[0].mesh = makeCylinder(size / 2, height, 256);
    } else if (scene == "nested") {
        if (size < 0) size = 21;
        objects = nestedScene(size);
    } else {
        std::fprintf(stderr, "bench_distance: unknown scene %s (sphere, tall or nested)\n",
                     scene.c_str());
        return 2;
    }
    if (scene != "nested") objects[0].rgba = glm::vec4(0.8f, 0.3f, 0.2f, 0.7f);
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
        if (inMemory)
            execl(self.c_str(), argv[0], "--stream", file.c_str(), "--threads", threadText.c_str(),
                  "--in-memory", (char*)nullptr);
        else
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
