// The one-process chain: voxelize → slice stream → separation → halftone → export.
//
// Data flow per slice:
//   stage 1 (serial, in order)   SliceStream::next        → ring slot z: object, distance, payload
//   stage 2 (serial, in order)   LayeredHalftoner::process (slice z − 1, looking at slice z)
//                                                         → a material buffer from the pool
//   stage 3 (parallel)           GcvfWriter::writeSlice    (resample, colour, PNG encode),
//                                                           then the buffer goes back to the pool
// The halftoner needs the next slice (its error may go there), so it runs one slice behind the
// stream; a last token without a slice flushes it.
// Slice slots: stages 1 and 2 run in order, so if the token that halftones slice z − kRing
// (its current slice) had not passed stage 2 when stage 1 refills that slot with slice z, the
// kRing tokens from it to z would all be live; at most kTokens < kRing are.
// Material buffers: stage 3 is parallel, so a slow export (a descheduled thread) may be passed
// by any number of later tokens, and a fixed ring of material slots would be lapped. Each
// material buffer therefore travels with its token; at most kTokens exist.
#include <metamer/print/Print.h>

#include <metamer/color/Separator.h>
#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/core/Memory.h>
#include <metamer/core/Progress.h>
#include <metamer/core/RunReport.h>
#include <metamer/export/MaterialStack.h>
#include <metamer/io/TextureSampler.h>
#include <metamer/slab/SliceStream.h>

#include <tbb/concurrent_queue.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <thread>

namespace metamer {

namespace {

using Clock = std::chrono::steady_clock;

// Measured costs on the reference machine (2 shared cores, docs/benchmarks.md), used only for
// the plan's time estimate.
constexpr double kSurfaceVoxelSeconds = 400e-9;  // voxelize, per surface voxel
constexpr double kBoxVoxelSeconds = 15e-9;       // distance + halftone + export, per bbox voxel (measured 13-15 ns)
// Bytes per voxel of a slice: a stream ring slot (object, distance, payload), a material
// buffer, and the halftoner's own slices (two error slices 32 B, two layer maps of a layer byte
// and a 4-byte key 10 B, the hash plane 8 B), held once.
constexpr double kRingSliceBytesPerVoxel = 12.0;
constexpr double kMaterialBytesPerVoxel = 1.0;
constexpr double kHalftonerBytesPerVoxel = 50.0;
// The slice stream's two workers (owner plane, sites and column pass with their payloads:
// 28 B each) and the slice the second one computes ahead (12 B).
constexpr double kStreamBytesPerVoxel = 2 * 28.0 + 12.0;
// The executable with its libraries before any work (`metamer --version`: 136 MB).
constexpr double kProcessBytes = 140e6;
constexpr double kBytesPerSurfaceVoxelAfterVoxelize = 64.0;  // column lists + payload table
constexpr double kToneBytesPerSurfaceVoxel = 20.0;  // the payloads' separated tones
constexpr double kLayerPngBytesPerPixel = 0.08;  // the run encoder's layers (measured: 0.079)

constexpr int kTokens = 4;
constexpr int kRing = kTokens + 3;

// No surface.vdb is written: the surface RGBA is kept by leaf, not as colour and alpha grids
// (the same values in about a tenth of the memory).
VoxelizeSettings voxelizeSettings(const PrintSettings& settings) {
    VoxelizeSettings s = settings.voxelize;
    s.compact = true;
    return s;
}

std::string bytesText(double b) {
    char s[64];
    if (b >= 1e9) std::snprintf(s, sizeof s, "%.2f GB", b / 1e9);
    else std::snprintf(s, sizeof s, "%.0f MB", b / 1e6);
    return s;
}

/// The material table of the output: the printer's materials in its order.
std::vector<MaterialInfo> printerMaterials(const Printer& printer) {
    std::vector<MaterialInfo> m;
    for (const auto& p : printer.materials) m.push_back({p.name, p.rgba});
    return m;
}

/// Tonal values per payload: raw tones the surface already carries (scene "cmykg") stay, every
/// other surface voxel is separated from its RGBA — what `metamer separate` does on a surface.
/// The RGBA comes from the voxelizer's table a block of payloads at a time (no RGBA column of
/// the whole payload table is kept).
std::vector<ToneValues> separatePayloads(const Separator& separator, const PayloadTable& payloads,
                                         const SurfaceRgba& surfaceRgba) {
    const size_t n = payloads.size();
    std::vector<ToneValues> tones(n);
    constexpr size_t kBlock = size_t(1) << 16;
    tbb::parallel_for(size_t(0), (n + kBlock - 1) / kBlock, [&](size_t block) {
        const size_t b = block * kBlock, e = std::min(n, b + kBlock);
        std::vector<size_t> missing;
        for (size_t i = b; i < e; ++i) {
            if (payloads.tone.empty() || payloads.tone[i][0] < 0.0f) missing.push_back(i);
            else tones[i] = payloads.tone[i];
        }
        std::vector<glm::vec4> rgba(missing.size());
        size_t hint = 0;
        for (size_t j = 0; j < missing.size(); ++j)
            rgba[j] = surfaceRgba.at(payloads.voxel[missing[j]], hint);
        std::vector<ToneValues> separated(missing.size());
        separator.rgbaToTone(rgba.data(), rgba.size(), separated.data());
        for (size_t j = 0; j < missing.size(); ++j) tones[missing[j]] = separated[j];
    });
    return tones;
}

/// The halftoner needs distances exactly only below d_near; deeper voxels it fills by their
/// object and payload's γ alone. The cap lies a little beyond d_near, so that the capped
/// distance (√float(cap²)) is deep whatever the rounding.
double distanceCap(double nearDepthMm) {
    return nearDepthMm * 1.01;
}

/// Per object ID, the payload that stands for all of the object's deep voxels where all its
/// payloads give deep voxels the same white → clear probability τ(γ) (one γ per object, or γ
/// at most the threshold everywhere, where τ is 0), else kNoPayload (the exact transform
/// everywhere). A NaN γ is never equal, so the halftoner sees and reports it as without the
/// cap.
std::vector<uint32_t> capPayloads(const PayloadTable& payloads,
                                  const std::vector<ToneValues>& tones, double threshold) {
    auto deepTau = [&](size_t i) { return whiteToClearProbability(tones[i][4], false, threshold); };
    int32_t maxId = 0;
    for (int32_t id : payloads.object) maxId = std::max(maxId, id);
    std::vector<uint32_t> first(size_t(maxId) + 1, kNoPayload);
    std::vector<char> uniform(size_t(maxId) + 1, 1);
    for (size_t i = 0; i < payloads.size(); ++i) {
        const size_t id = size_t(payloads.object[i]);
        if (first[id] == kNoPayload)
            first[id] = uint32_t(i);
        else if (!(deepTau(i) == deepTau(first[id])))
            uniform[id] = 0;
    }
    for (size_t id = 0; id < first.size(); ++id)
        if (!uniform[id]) first[id] = kNoPayload;
    return first;
}

MaterialVolumeInfo materialInfo(const Printer& printer, glm::ivec3 dims, glm::dvec3 voxel,
                                glm::dvec3 origin, const nlohmann::json& metadata) {
    MaterialVolumeInfo info;
    info.dims = dims;
    info.voxelSize = voxel;
    info.originMm = origin;
    info.materials = printerMaterials(printer);
    info.metadata = metadata;
    return info;
}

} // namespace

std::string PrintPlan::summary() const {
    char s[1024];
    std::snprintf(s, sizeof s,
                  "plan: %d × %d × %d voxels (%.3g in the bounding box), ~%.3g surface voxels\n"
                  "      slices %d..%d of %d (computing from %d), %d printer layers of %d × %d\n"
                  "      estimated %.0f s, peak memory %s, output %s\n",
                  voxelize.dims.x, voxelize.dims.y, voxelize.dims.z, voxelize.boundingBoxVoxels,
                  voxelize.estimatedSurfaceVoxels, zBegin, zEnd - 1, voxelize.dims.z,
                  streamBegin, gcvf.layers, gcvf.width, gcvf.height, estimatedSeconds,
                  bytesText(estimatedPeakBytes).c_str(), bytesText(estimatedOutputBytes).c_str());
    return s;
}

PrintPlan planPrint(const std::vector<VoxelizeObject>& objects, const PrintSettings& settings) {
    PrintPlan plan;
    plan.voxelize = planVoxelization(objects, voxelizeSettings(settings));
    const glm::ivec3 dims = plan.voxelize.dims;
    if (settings.zBegin >= dims.z)
        throw UsageError("--slices " + std::to_string(settings.zBegin) + ":…: the print has " +
                         std::to_string(dims.z) + " slices (0.." + std::to_string(dims.z - 1) +
                         ")");
    plan.zBegin = settings.zBegin;
    plan.zEnd = std::min(settings.zEnd, dims.z);
    LayeredHalftoner halftoner(settings.halftone, settings.printer, dims,
                               settings.voxelize.voxelSize);
    plan.streamBegin = halftoner.bandStart(plan.zBegin);
    const glm::ivec3 shard(dims.x, dims.y, plan.zEnd - plan.zBegin);
    plan.gcvf = planGcvf(materialInfo(settings.printer, shard, settings.voxelize.voxelSize,
                                      plan.voxelize.originMm, halftoner.metadata()),
                         settings.gcvf);
    const double box = double(dims.x) * dims.y * (plan.zEnd - plan.streamBegin);
    const double slice = double(dims.x) * dims.y;
    const double cores = double(std::max(1u, std::thread::hardware_concurrency()));
    plan.estimatedSeconds = (plan.voxelize.estimatedSurfaceVoxels * kSurfaceVoxelSeconds +
                             box * kBoxVoxelSeconds) *
                            2.0 / std::min(cores, 8.0);
    // The surface grids are still held while the stream builds its column lists and payload
    // table from them, so the two add up (a 1.04e10-voxel job peaked at 3.19 GB against the
    // 4.00 GB this says; the default scene at 60 mm 0.98 against 1.11 GB, at 20 mm 0.26
    // against 0.31 GB).
    plan.estimatedPeakBytes =
        kProcessBytes + plan.voxelize.estimatedBytes +
        plan.voxelize.estimatedSurfaceVoxels *
            (kBytesPerSurfaceVoxelAfterVoxelize + kToneBytesPerSurfaceVoxel) +
        slice * (kRing * kRingSliceBytesPerVoxel + kTokens * kMaterialBytesPerVoxel +
                 kHalftonerBytesPerVoxel + kStreamBytesPerVoxel);
    plan.estimatedOutputBytes =
        double(plan.gcvf.width) * plan.gcvf.height * plan.gcvf.layers * kLayerPngBytesPerPixel;
    const uint64_t limit = settings.voxelize.memoryLimitBytes
                               ? settings.voxelize.memoryLimitBytes
                               : uint64_t(double(availableMemoryBytes()) * 0.8);
    if (plan.estimatedPeakBytes > double(limit))
        throw InputError("print: the job needs about " + bytesText(plan.estimatedPeakBytes) +
                         " of memory but " + bytesText(double(limit)) +
                         " is available; use a larger --voxel or a smaller --size");
    return plan;
}

PrintResult print(std::vector<VoxelizeObject>& objects, const PrintSettings& settings,
                  TextureSampler& textures, const std::string& output,
                  const std::string& commandLine) {
    const Clock::time_point start = Clock::now();
    PrintResult result;
    result.plan = planPrint(objects, settings);
    const PrintPlan& plan = result.plan;
    logVerbose(plan.summary());

    SurfaceVolume volume = voxelize(objects, voxelizeSettings(settings), textures);
    if (std::all_of(volume.objects.begin(), volume.objects.end(),
                    [](const ObjectInfo& o) { return o.surfaceVoxels == 0; })) {
        std::string sources;
        for (const ObjectInfo& o : volume.objects)
            sources += (sources.empty() ? "" : ", ") + o.source;
        throw InputError("print: nothing to print: no object (" + sources +
                         ") encloses a voxel centre at this voxel size; a closed mesh with "
                         "volume, a smaller --voxel or a larger --size is needed");
    }
    const glm::ivec3 dims = volume.dims;
    const int32_t W = dims.x, H = dims.y;
    const size_t n = size_t(W) * size_t(H);

    LayeredHalftoner halftoner(settings.halftone, settings.printer, dims, volume.voxelSize);
    // The halftoner looks one slice ahead, so the stream runs one past the last slice.
    SliceStreamOptions range;
    range.zBegin = plan.streamBegin;
    range.zEnd = std::min(plan.zEnd + 1, dims.z);
    range.payloadRgba = false; // separated from volume.surfaceRgba below
    std::unique_ptr<SliceStream> stream;
    {
        StageTimer timer("columns");
        stream = std::make_unique<SliceStream>(volume, range);
    }
    // The stream keeps what it needs (the payloads, the column lists, the owner and solid
    // planes as changes); the grids can go, before the tones are allocated.
    volume.object.reset();
    volume.ownerRuns.reset();
    for (auto& g : volume.solids) g.reset();
    volume.surface.reset();
    volume.color.reset();
    volume.alpha.reset();
    for (auto& t : volume.tone) t.reset();
    const PayloadTable& payloads = stream->payloads();

    std::vector<ToneValues> tones;
    {
        StageTimer timer("separate");
        const Separator separator(settings.profile);
        tones = separatePayloads(separator, payloads, *volume.surfaceRgba);
        volume.surfaceRgba.reset();
    }
    {
        const std::vector<uint32_t> cap =
            capPayloads(payloads, tones, settings.halftone.threshold);
        const double capMm = distanceCap(settings.halftone.nearDepthMm);
        stream->setDistanceCap(capMm, cap);
        char line[160];
        std::snprintf(line, sizeof line,
                      "print: distances exact up to %.4g mm for %td of %zu objects (one deep "
                      "τ each), everywhere for the others",
                      capMm,
                      std::count_if(cap.begin(), cap.end(),
                                    [](uint32_t p) { return p != kNoPayload; }),
                      volume.objects.size());
        logVerbose(line);
    }

    MaterialVolumeInfo info =
        materialInfo(settings.printer, glm::ivec3(W, H, plan.zEnd - plan.zBegin),
                     volume.voxelSize,
                     volume.originMm + glm::dvec3(0.0, 0.0, plan.zBegin * volume.voxelSize.z),
                     halftoner.metadata());
    GcvfOptions gcvfOptions = settings.gcvf;
    gcvfOptions.commandLine = commandLine;
    gcvfOptions.job.inputSlices = dims.z;  // the writer places these slices' layers in the job
    gcvfOptions.job.sliceBegin = plan.zBegin;
    gcvfOptions.job.originMm = volume.originMm;
    GcvfWriter writer(output, info, gcvfOptions);

    std::vector<Slice> ring(kRing);
    auto sliceOf = [&](int32_t z) -> Slice& { return ring[size_t(z - plan.streamBegin) % kRing]; };
    // A material slice in flight between stages 2 and 3 (z < 0: none).
    struct Material {
        int32_t z = -1;
        std::vector<uint8_t> voxels;
    };
    tbb::concurrent_queue<Material*> pool;
    std::vector<std::unique_ptr<Material>> buffers(kTokens);
    for (auto& b : buffers) {
        b = std::make_unique<Material>();
        b->voxels.resize(n);
        pool.push(b.get());
    }
    auto view = [&](const Slice& s) {
        HalftoneSlice h;
        h.z = s.z;
        h.object = s.object.data();
        h.distance = s.distance.data();
        h.payload = s.payload.data();
        h.toneTable = tones.data();
        h.toneTableSize = tones.size();
        return h;
    };

    double distanceSeconds = 0, halftoneSeconds = 0;
    std::atomic<double> exportSeconds{0};
    std::once_flag firstSlice;
    Progress progress("print", uint64_t(plan.zEnd - plan.zBegin));
    int32_t nextZ = plan.streamBegin;
    const int32_t streamEnd = range.zEnd;
    bool flushed = false;
    // A token is the z of the slice the stream produced (or streamEnd for the flush token);
    // stage 2 turns it into the material slice it finished (or nullptr for none).
    tbb::parallel_pipeline(
        kTokens,
        tbb::make_filter<void, int32_t>(
            tbb::filter_mode::serial_in_order,
            [&](tbb::flow_control& fc) -> int32_t {
                if (nextZ < streamEnd) {
                    const Clock::time_point t0 = Clock::now();
                    if (!stream->next(sliceOf(nextZ)))
                        throw Error("print: the slice stream ended before slice " +
                                    std::to_string(nextZ));
                    distanceSeconds +=
                        std::chrono::duration<double>(Clock::now() - t0).count();
                    return nextZ++;
                }
                if (!flushed) {
                    flushed = true;
                    return streamEnd;
                }
                fc.stop();
                return -1;
            }) &
            tbb::make_filter<int32_t, Material*>(
                tbb::filter_mode::serial_in_order,
                [&](int32_t z) -> Material* {
                    // Slice z − 1 is halftoned now that slice z (its look-ahead) exists.
                    const int32_t done = z - 1;
                    if (done < plan.streamBegin || done >= plan.zEnd) return nullptr;
                    const Clock::time_point t0 = Clock::now();
                    Material* m = nullptr;
                    // Never empty: each live token holds at most one buffer.
                    if (!pool.try_pop(m)) throw Error("print: no free material buffer");
                    m->z = done >= plan.zBegin ? done : -1;
                    const HalftoneSlice current = view(sliceOf(done));
                    HalftoneSlice next;
                    const bool hasNext = z < streamEnd;
                    if (hasNext) next = view(sliceOf(z));
                    halftoner.process(current, hasNext ? &next : nullptr, m->voxels.data());
                    halftoneSeconds +=
                        std::chrono::duration<double>(Clock::now() - t0).count();
                    return m;
                }) &
            tbb::make_filter<Material*, void>(
                tbb::filter_mode::parallel, [&](Material* m) {
                    if (!m) return;
                    struct Release {
                        tbb::concurrent_queue<Material*>& pool;
                        Material* m;
                        ~Release() { pool.push(m); }
                    } release{pool, m};
                    const int32_t z = m->z;
                    if (z < 0) return;
                    const Clock::time_point t0 = Clock::now();
                    writer.writeSlice(z - plan.zBegin, m->voxels.data());
                    std::call_once(firstSlice, [&] {
                        result.secondsToFirstSlice =
                            std::chrono::duration<double>(Clock::now() - start).count();
                    });
                    const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
                    double old = exportSeconds.load();
                    while (!exportSeconds.compare_exchange_weak(old, old + dt)) {
                    }
                    progress.advance();
                }));
    progress.finish();
    {
        StageTimer timer("finish");
        writer.finish();
    }
    RunReport& report = RunReport::current();
    report.addStageSeconds("distance", distanceSeconds);
    report.addStageSeconds("halftone", halftoneSeconds);
    report.addStageSeconds("export", exportSeconds.load());
    report.setValue("seconds_to_first_slice", result.secondsToFirstSlice);
    result.materialVoxels = writer.voxelCounts();
    return result;
}

} // namespace metamer
