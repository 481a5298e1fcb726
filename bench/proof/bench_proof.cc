// bench_proof: nanoseconds per path and per-pixel noise of `metamer proof`'s renderer on
// synthetic arrangements of the virtual printer's materials (docs/benchmarks.md, "Soft proof").
//
//   bench_proof [SIZE] [SPP]     (default 128 × 128 pixels, 62 samples per pixel)
//
// Scenes: a 12 × 12 × 4 mm patch of the J750's voxel (cyan shell 0.5 mm on a white core, the
// virtual printer's patch) front-lit matte, the same back-lit polished, and a clear 4 mm cube
// with a white core (a translucent part with an opaque one inside) front-lit.
#include <metamer/proof/Proof.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

using namespace metamer;

namespace {

template <class F> OpticalVolume arrangement(glm::ivec3 n, glm::dvec3 voxel, F material) {
    const ProofOptics o = proofOptics(virtualPrinterPreset("j750-synthetic"));
    OpticalVolume v;
    v.media.assign(o.media.begin(), o.media.end());
    v.refractiveIndex = o.refractiveIndex;
    v.dims = n;
    v.voxelSize = voxel;
    v.voxels.resize(size_t(n.x) * size_t(n.y) * size_t(n.z));
    for (int z = 0; z < n.z; ++z)
        for (int y = 0; y < n.y; ++y)
            for (int x = 0; x < n.x; ++x)
                v.voxels[(size_t(z) * size_t(n.y) + size_t(y)) * size_t(n.x) + size_t(x)] =
                    uint8_t(material(x, y, z) + 1);
    return v;
}

void run(const char* name, const OpticalVolume& v, ProofSettings s) {
    const auto t0 = std::chrono::steady_clock::now();
    const ProofImage img = renderProof(v, s);
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("%-28s %9.3f s  %8.0f ns/path  %7.1f collisions/path  noise: mean SE %.4f, "
                "relative %.1f %%\n",
                name, sec, sec * 1e9 / double(img.paths),
                double(img.collisions) / double(img.paths), img.meanStandardError,
                100.0 * img.meanRelativeError);
}

} // namespace

int main(int argc, char** argv) {
    const int size = argc > 1 ? std::atoi(argv[1]) : 128;
    const int spp = argc > 2 ? std::atoi(argv[2]) : 62;
    const glm::dvec3 j750(0.0423, 0.0847, 0.027);
    // 12 × 4 × 12 mm (x, y, z): the face looks along y at the front camera.
    const glm::ivec3 n(int(12 / j750.x), int(4 / j750.y), int(12 / j750.z));
    const OpticalVolume patch = arrangement(n, j750, [&](int x, int y, int z) {
        const double d = std::min({x * j750.x, y * j750.y, z * j750.z, (n.x - 1 - x) * j750.x,
                                   (n.y - 1 - y) * j750.y, (n.z - 1 - z) * j750.z});
        return d < 0.5 ? kOpticalCyan : kOpticalWhite;
    });
    const glm::ivec3 c(int(4 / j750.x), int(4 / j750.y), int(4 / j750.z));
    const OpticalVolume nested = arrangement(c, j750, [&](int x, int y, int z) {
        const double dx = (x + 0.5) * j750.x - 2, dy = (y + 0.5) * j750.y - 2,
                     dz = (z + 0.5) * j750.z - 2;
        return dx * dx + dy * dy + dz * dz < 1.0 ? kOpticalWhite : kOpticalClear;
    });
    std::printf("%d x %d pixels, %d samples per pixel; J750 voxels\n", size, size, spp);
    ProofSettings s;
    s.width = s.height = size;
    s.samplesPerPixel = spp;
    run("patch, front, matte", patch, s);
    ProofSettings b = s;
    b.light = ProofLight::Back;
    b.finish = SurfaceFinish::Polished;
    run("patch, back, polished", patch, b);
    run("clear cube + white core", nested, s);
    return 0;
}
