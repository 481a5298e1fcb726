// The one-process chain: voxelize → slice stream → separation → halftone → export.
//
// Data flow per slice:
//   stage 1 (serial, in order)   SliceStream::next        → ring slot z: object, distance, payload
//   stage 2 (serial, in order)   HalftoneFeed::feed        (halftones slice z − 1, looking at
//                                                          slice z) → a material buffer from
//                                                          the pool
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
#include <metamer/halftone/HalftoneFeed.h>
#include <metamer/io/TextureSampler.h>
#include <metamer/slab/SliceStream.h>

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/concurrent_queue.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <optional>
#include <thread>

namespace metamer {

namespace {

using Clock = std::chrono::steady_clock;

// Measured costs on the reference machine (2 shared cores, docs/benchmarks.md), used only for
// the plan's time estimate.
constexpr double kSurfaceVoxelSeconds = 400e-9; // voxelize, per surface voxel
constexpr double kBoxVoxelSeconds =
    15e-9; // distance + halftone + export, per bbox voxel (measured 13-15 ns)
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
constexpr double kBytesPerSurfaceVoxelAfterVoxelize = 64.0; // column lists + payload table
constexpr double kVoxelizeBytesPerSurfaceVoxel = 50.0;      // planVoxelization's, compact
constexpr double kToneBytesPerSurfaceVoxel = 20.0;          // the payloads' separated tones
// A frontier's memory between bands: two remembered voxels of 28 B per column it covers.
constexpr double kFrontierBytesPerColumn = 2 * 28.0;
constexpr double kLayerPngBytesPerPixel = 0.08; // the run encoder's layers (measured: 0.079)

constexpr int kTokens = 4;
constexpr int kRing = kTokens + 3;

// No surface.vdb is written: the surface RGBA is kept by leaf, not as colour and alpha grids
// (the same values in about a tenth of the memory).
VoxelizeSettings voxelizeSettings(const PrintSettings& settings) {
    VoxelizeSettings s = settings.voxelize;
    s.compact = true;
    // The voxelization's own memory check assumes the whole surface at once; planPrint's
    // counts what the bands hold.
    s.memoryLimitBytes = UINT64_MAX;
    return s;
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
            if (payloads.tone.empty() || payloads.tone[i][0] < 0.0f)
                missing.push_back(i);
            else
                tones[i] = payloads.tone[i];
        }
        std::vector<glm::vec4> rgba(missing.size());
        size_t hint = 0;
        for (size_t j = 0; j < missing.size(); ++j)
            rgba[j] = surfaceRgba.at(payloads.voxel[missing[j]], hint);
        std::vector<ToneValues> separated(missing.size());
        separator.rgbaToTone(rgba.data(), rgba.size(), separated.data());
        for (size_t j = 0; j < missing.size(); ++j)
            tones[missing[j]] = separated[j];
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
    for (int32_t id : payloads.object)
        maxId = std::max(maxId, id);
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

/// The stream is computed in bands of this many slices, each from its own voxelization of the
/// banded objects (docs/banded-stream.md): the first layer waits for one band, and the
/// surface held is about one band's.
constexpr int32_t kBandSlices = 256;

/// Slices beyond a band that its voxelization covers: every surface voxel that can be nearer
/// than the cap to a voxel of the band (|Δz| · voxel z < cap), and one more.
int32_t bandReach(double capMm, double voxelZ) {
    return int32_t(std::ceil(capMm / voxelZ)) + 1;
}

/// Whether every surface voxel of obj gets one tone known before voxelizing: raw cmykg tones
/// (as separatePayloads keeps them), or one RGBA (uniformSurfaceRgba).
bool toneKnown(const VoxelizeObject& obj) {
    if (obj.cmykg) return (*obj.cmykg)[0] >= 0.0f;
    return uniformSurfaceRgba(obj).has_value();
}

/// Per object: that tone (the RGBA separated as the voxels' would be), else nullopt. Such an
/// object's deep voxels all halftone alike, so its distances are needed only within the cap,
/// and its deep voxels can take this tone.
std::vector<std::optional<ToneValues>> knownTones(const std::vector<VoxelizeObject>& objects,
                                                  const Separator& separator) {
    std::vector<std::optional<ToneValues>> tones(objects.size());
    for (size_t o = 0; o < objects.size(); ++o) {
        const VoxelizeObject& obj = objects[o];
        if (!toneKnown(obj)) continue;
        if (obj.cmykg) {
            tones[o] = *obj.cmykg;
            continue;
        }
        const glm::vec4 c = *uniformSurfaceRgba(obj);
        ToneValues t;
        separator.rgbaToTone(&c, 1, &t);
        tones[o] = t;
    }
    return tones;
}

/// Frees a volume's grids once a stream has been built from it; its surfaceRgba stays for
/// the separation.
void releaseGrids(SurfaceVolume& volume) {
    volume.object.reset();
    volume.ownerRuns.reset();
    for (auto& g : volume.solids)
        g.reset();
    volume.surface.reset();
    volume.color.reset();
    volume.alpha.reset();
    for (auto& t : volume.tone)
        t.reset();
}

/// A voxel size `factor` times larger, as --voxel takes it.
std::string voxelSuggestion(const glm::dvec3& voxel, double factor) {
    return fmt::format("{:.3g},{:.3g},{:.3g}", voxel.x * factor, voxel.y * factor,
                       voxel.z * factor);
}

/// The slices one band's voxelization covers: the band and the cap's reach on both sides.
double bandSpanSlices(const PrintSettings& settings) {
    return kBandSlices + 2.0 * bandReach(distanceCap(settings.halftone.nearDepthMm),
                                         settings.voxelize.voxelSize.z);
}

/// The part of the peak memory that does not shrink with a larger voxel.
double fixedBytes(const VoxelizePlan& voxelize) {
    return kProcessBytes + voxelize.meshBytes + 64e6;
}

/// The peak memory of a print at settings' voxel, whose voxelization plan is `voxelize`.
double peakBytes(const std::vector<VoxelizeObject>& objects, const PrintSettings& settings,
                 const VoxelizePlan& voxelize) {
    const double slice = double(voxelize.dims.x) * voxelize.dims.y;
    // The surface held at once: each object's share that one band's voxelization covers
    // and, for an object whose tones vary, its frontier (two surface voxels per column it
    // covers, at most) and what the frontier remembers between bands. The band's grids are
    // still held while the stream builds its column lists and payload table from them, so the
    // two add up (before the bands, a 1.04e10-voxel job peaked at 3.19 GB against the 4.00 GB
    // this said; the default scene at 60 mm 0.98 against 1.11 GB, at 20 mm 0.26 against
    // 0.31 GB).
    const double bandSpan = bandSpanSlices(settings);
    double bandSurface = 0, frontierColumns = 0;
    for (size_t o = 0; o < objects.size(); ++o) {
        const double s = voxelize.objectSurfaceVoxels[o];
        const auto [z0, z1] = voxelize.objectSlices[o];
        bandSurface += s * std::min(1.0, bandSpan / std::max(1.0, z1 - z0));
        if (toneKnown(objects[o])) continue;
        frontierColumns += std::min({slice, voxelize.objectColumns[o], s});
    }
    return fixedBytes(voxelize) +
           (bandSurface + 2 * frontierColumns) *
               (kVoxelizeBytesPerSurfaceVoxel + kBytesPerSurfaceVoxelAfterVoxelize +
                kToneBytesPerSurfaceVoxel) +
           frontierColumns * kFrontierBytesPerColumn +
           slice * (kRing * kRingSliceBytesPerVoxel + kTokens * kMaterialBytesPerVoxel +
                    kHalftonerBytesPerVoxel + kStreamBytesPerVoxel);
}

} // namespace

std::string PrintPlan::summary() const {
    return fmt::format(
        "plan: {} × {} × {} voxels ({:.3g} in the bounding box), ~{:.3g} surface voxels\n"
        "      slices {}..{} of {} (computing from {}), {} printer layers of {} × {}\n"
        "      estimated {:.0f} s, peak memory {}, output {}\n",
        voxelize.dims.x, voxelize.dims.y, voxelize.dims.z, voxelize.boundingBoxVoxels,
        voxelize.estimatedSurfaceVoxels, zBegin, zEnd - 1, voxelize.dims.z, streamBegin,
        gcvf.layers, gcvf.width, gcvf.height, estimatedSeconds, bytesText(estimatedPeakBytes),
        bytesText(estimatedOutputBytes));
}

PrintPlan planPrint(const std::vector<VoxelizeObject>& objects, const PrintSettings& settings) {
    PrintPlan plan;
    plan.voxelize = planVoxelization(objects, voxelizeSettings(settings));
    const glm::ivec3 dims = plan.voxelize.dims;
    if (settings.zBegin >= dims.z)
        throw UsageError("the slice range starts at slice " + std::to_string(settings.zBegin) +
                         ", but the print has " + std::to_string(dims.z) + " slices (0.." +
                         std::to_string(dims.z - 1) + ")");
    plan.zBegin = settings.zBegin;
    plan.zEnd = std::min(settings.zEnd, dims.z);
    // Memory first: an impossible job is refused before anything of its size is made.
    plan.estimatedPeakBytes = peakBytes(objects, settings, plan.voxelize);
    const uint64_t limit = settings.voxelize.memoryLimitBytes
                               ? settings.voxelize.memoryLimitBytes
                               : uint64_t(double(availableMemoryBytes()) * 0.8);
    if (plan.estimatedPeakBytes > double(limit)) {
        // The voxel that would fit: the estimate at a larger voxel, grown until it fits (the
        // fixed part does not shrink with the voxel, so no closed form holds).
        const double fixed = fixedBytes(plan.voxelize);
        std::string remedy =
            "; no voxel size fits: the process and the meshes alone need " + bytesText(fixed);
        glm::dvec3 voxel(0.0);
        if (fixed < 0.9 * double(limit)) {
            double factor =
                std::sqrt((plan.estimatedPeakBytes - fixed) / (0.9 * double(limit) - fixed));
            for (int attempt = 0; attempt < 40; ++attempt, factor *= 1.1) {
                PrintSettings larger = settings;
                larger.voxelize.voxelSize = settings.voxelize.voxelSize * factor;
                larger.voxelize.memoryLimitBytes = UINT64_MAX / 2;
                if (peakBytes(objects, larger,
                              planVoxelization(objects, voxelizeSettings(larger))) <=
                    0.9 * double(limit)) {
                    voxel = larger.voxelize.voxelSize;
                    remedy = "; a voxel of about " + voxelSuggestion(voxel, 1.0) +
                             " mm, or a smaller print, would fit";
                    break;
                }
            }
        }
        throw MemoryLimitError("the job needs about " + bytesText(plan.estimatedPeakBytes) +
                                   " of memory but " + bytesText(double(limit)) + " is available" +
                                   remedy,
                               voxel);
    }
    LayeredHalftoner halftoner(settings.halftone, settings.printer, dims,
                               settings.voxelize.voxelSize);
    plan.streamBegin = halftoner.bandStart(plan.zBegin);
    const glm::ivec3 shard(dims.x, dims.y, plan.zEnd - plan.zBegin);
    plan.gcvf = planGcvf(halftoneOutputInfo(halftoner, settings.printer, shard,
                                            settings.voxelize.voxelSize, plan.voxelize.originMm),
                         settings.gcvf);
    const double box = double(dims.x) * dims.y * (plan.zEnd - plan.streamBegin);
    const double cores = double(std::max(1u, std::thread::hardware_concurrency()));
    // The surface a run voxelizes: each object's share in the slices it computes (a shard's,
    // with the halftoner's restart band before them), plus the bands' overlap.
    double surface = 0;
    for (size_t o = 0; o < objects.size(); ++o) {
        const auto [z0, z1] = plan.voxelize.objectSlices[o];
        const double inRange =
            std::min<double>(z1, plan.zEnd) - std::max<double>(z0, plan.streamBegin);
        surface += plan.voxelize.objectSurfaceVoxels[o] *
                   std::clamp(inRange / std::max(1.0, z1 - z0), 0.0, 1.0);
    }
    const double bandSpan = bandSpanSlices(settings);
    surface *= bandSpan / kBandSlices;
    plan.estimatedSeconds =
        (surface * kSurfaceVoxelSeconds + box * kBoxVoxelSeconds) * 2.0 / std::min(cores, 8.0);
    plan.estimatedOutputBytes =
        double(plan.gcvf.width) * plan.gcvf.height * plan.gcvf.layers * kLayerPngBytesPerPixel;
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

    const std::unique_ptr<VoxelizePrelude> prelude =
        prepareVoxelization(objects, voxelizeSettings(settings), textures);
    const std::vector<ObjectInfo>& table = prelude->objects();
    if (std::all_of(table.begin(), table.end(),
                    [](const ObjectInfo& o) { return o.surfaceVoxels == 0; })) {
        std::string sources;
        for (const ObjectInfo& o : table)
            sources += (sources.empty() ? "" : ", ") + o.source;
        throw InputError("nothing to print: no object (" + sources +
                         ") encloses a voxel centre at this voxel size; a closed mesh with "
                         "volume, a smaller voxel or a larger print is needed");
    }
    const glm::ivec3 dims = prelude->plan().dims;
    const glm::dvec3 voxelSize = settings.voxelize.voxelSize;
    const int32_t W = dims.x, H = dims.y;
    const size_t n = size_t(W) * size_t(H);

    LayeredHalftoner halftoner(settings.halftone, settings.printer, dims, voxelSize);
    HalftoneFeed feed(halftoner, plan.zBegin, plan.zEnd, dims.z);
    const Separator separator(settings.profile);
    const double capMm = distanceCap(settings.halftone.nearDepthMm);
    const int32_t streamEnd = feed.end();

    // Every object is streamed in bands (docs/banded-stream.md). An object whose every surface
    // voxel has one tone known now needs its distances only within the cap, and its deep
    // voxels take that tone. Every other object's deep voxels need their exact nearest surface
    // voxel, which may lie far from the band: the band's voxelization adds, per column, the
    // object's nearest surface voxels beyond it (its frontier).
    const std::vector<std::optional<ToneValues>> known = knownTones(objects, separator);
    std::vector<char> include(objects.size(), 0), beyond(objects.size(), 0);
    for (size_t o = 0; o < objects.size(); ++o) {
        if (table[o].ownedVoxels == 0) continue;
        include[o] = 1;
        // An object that owns voxels but has no surface voxel (others own its whole boundary
        // layer) has no payload anywhere: its voxels are white at an infinite distance, which
        // a band's stream gives them without a cap.
        beyond[o] = !known[o] && table[o].surfaceVoxels > 0;
    }
    const bool anyBeyond = std::count(beyond.begin(), beyond.end(), 1) > 0;
    SliceFrontier frontier(beyond);
    uint64_t frontierVoxels = 0, frontierRemembered = 0;

    // A stream per band of slices, from a voxelization of the band and the slices within the
    // cap's reach of it. A band's table reuses the buffer of an earlier band none of whose
    // slices is in the ring any more (so none is being halftoned), and carries the band's
    // number as its version, so that the halftoner sees a new table.
    const int32_t reach = bandReach(capMm, voxelSize.z);
    struct ToneBuffer {
        std::vector<ToneValues> tones;
        int32_t lastZ = INT32_MIN; // the last slice of the band that used it
    };
    std::vector<std::unique_ptr<ToneBuffer>> toneBuffers;
    ToneBuffer* bandBuffer = nullptr;
    std::unique_ptr<SliceStream> bandStream;
    int32_t bandEnd = plan.streamBegin, bandIndex = -1;
    auto openBand = [&](int32_t b0) {
        const int32_t b1 = std::min(streamEnd, b0 + kBandSlices);
        // The last band's planes are reused; its surface is freed before this band's is made.
        std::shared_ptr<SliceStreamBuffers> buffers;
        if (bandStream) buffers = bandStream->releaseBuffers();
        bandStream.reset();
        frontier.nextZ0 = b1 - reach;
        SurfaceVolume volume = voxelizeSlices(*prelude, b0 - reach, b1 + reach, include,
                                              anyBeyond ? &frontier : nullptr);
        frontierVoxels += frontier.lastVoxels;
        frontierRemembered += frontier.lastRemembered;
        SliceStreamOptions range;
        range.zBegin = b0;
        range.zEnd = b1;
        range.payloadRgba = false;
        range.buffers = std::move(buffers);
        {
            StageTimer timer("columns");
            bandStream = std::make_unique<SliceStream>(volume, range);
        }
        releaseGrids(volume);
        bandIndex++;
        bandBuffer = nullptr;
        for (const auto& buffer : toneBuffers)
            if (buffer->lastZ < b0 - kRing) bandBuffer = buffer.get();
        if (!bandBuffer) {
            toneBuffers.push_back(std::make_unique<ToneBuffer>());
            bandBuffer = toneBuffers.back().get();
        }
        bandBuffer->lastZ = b1 - 1;
        std::vector<ToneValues>& tones = bandBuffer->tones;
        {
            StageTimer timer("separate");
            tones = separatePayloads(separator, bandStream->payloads(), *volume.surfaceRgba);
        }
        // Deep voxels of an object of known tone take it, from an entry of its own (the band
        // may hold none of its surface voxels). A frontier object's deep voxels can take one
        // of its payloads where all of them in the band (which hold every nearest surface
        // voxel of its voxels here) halftone deep voxels alike.
        std::vector<uint32_t> cap(objects.size() + 1, kNoPayload);
        if (anyBeyond) {
            const std::vector<uint32_t> uniform =
                capPayloads(bandStream->payloads(), tones, settings.halftone.threshold);
            for (size_t o = 0; o < objects.size(); ++o)
                if (beyond[o] && o + 1 < uniform.size()) cap[o + 1] = uniform[o + 1];
        }
        for (size_t o = 0; o < objects.size(); ++o)
            if (include[o] && known[o] && table[o].surfaceVoxels > 0) {
                if (tones.size() >= size_t(kNoPayload))
                    throw InputError("slices " + std::to_string(b0) + ".." +
                                     std::to_string(b1 - 1) +
                                     " need more than 2^32 − 1 "
                                     "payloads; a larger voxel is needed");
                cap[o + 1] = uint32_t(tones.size());
                tones.push_back(*known[o]);
            }
        bandStream->setDistanceCap(capMm, cap);
        bandEnd = b1;
    };
    logVerbose("print: " + std::to_string(std::count(include.begin(), include.end(), 1)) +
               " objects streamed in bands of " + std::to_string(kBandSlices) +
               " slices (voxelized " + std::to_string(reach) + " slices beyond each band), " +
               std::to_string(std::count(beyond.begin(), beyond.end(), 1)) +
               " of them with their nearest surface voxels beyond the band (their tones "
               "vary); distances of the others exact up to " +
               fmt::format("{:.4g}", capMm) + " mm");

    const MaterialVolumeInfo info = halftoneOutputInfo(
        halftoner, settings.printer, glm::ivec3(W, H, plan.zEnd - plan.zBegin), voxelSize,
        plan.voxelize.originMm + glm::dvec3(0.0, 0.0, plan.zBegin * voxelSize.z));
    GcvfOptions gcvfOptions = settings.gcvf;
    gcvfOptions.commandLine = commandLine;
    gcvfOptions.job.inputSlices = dims.z; // the writer places these slices' layers in the job
    gcvfOptions.job.sliceBegin = plan.zBegin;
    gcvfOptions.job.originMm = plan.voxelize.originMm;
    GcvfWriter writer(output, info, gcvfOptions);

    std::vector<Slice> ring(kRing);
    // The tone table each ring slot's payloads index.
    struct SliceTones {
        const std::vector<ToneValues>* table = nullptr;
        uint64_t version = 0; // the band's, since its table reuses an earlier band's buffer
    };
    std::vector<SliceTones> ringTones(kRing);
    auto slotOf = [&](int32_t z) { return size_t(z - plan.streamBegin) % kRing; };
    auto sliceOf = [&](int32_t z) -> Slice& { return ring[slotOf(z)]; };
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
    auto view = [&](int32_t z) {
        const SliceTones& t = ringTones[slotOf(z)];
        return HalftoneSlice::fromStream(sliceOf(z), *t.table, t.version);
    };

    double distanceSeconds = 0, halftoneSeconds = 0;
    std::atomic<double> exportSeconds{0};
    std::once_flag firstSlice;
    Progress progress("print", uint64_t(plan.zEnd - plan.zBegin));
    int32_t nextZ = plan.streamBegin;
    bool flushed = false;
    // A token is the z of the slice the stream produced (or streamEnd for the flush token);
    // stage 2 turns it into the material slice it finished (or nullptr for none).
    tbb::parallel_pipeline(
        kTokens,
        tbb::make_filter<void, int32_t>(
            tbb::filter_mode::serial_in_order,
            [&](tbb::flow_control& fc) -> int32_t {
                if (nextZ < streamEnd) {
                    if (nextZ >= bandEnd) openBand(nextZ);
                    const Clock::time_point t0 = Clock::now();
                    Slice& slice = sliceOf(nextZ);
                    if (!bandStream->next(slice) || slice.z != nextZ)
                        throw Error("the slice stream ended before slice " + std::to_string(nextZ));
                    ringTones[slotOf(nextZ)] =
                        SliceTones{&bandBuffer->tones, uint64_t(bandIndex) + 1};
                    distanceSeconds += std::chrono::duration<double>(Clock::now() - t0).count();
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
                    // The feed halftones slice z − 1 now that slice z (its look-ahead) is
                    // here; the flush token finishes it.
                    const Clock::time_point t0 = Clock::now();
                    Material* m = nullptr;
                    // Never empty: each live token holds at most one buffer.
                    if (!pool.try_pop(m)) throw Error("no free material buffer");
                    m->z = z < streamEnd ? feed.feed(view(z), m->voxels.data())
                                         : feed.finish(m->voxels.data());
                    halftoneSeconds += std::chrono::duration<double>(Clock::now() - t0).count();
                    return m;
                }) &
            tbb::make_filter<Material*, void>(tbb::filter_mode::parallel, [&](Material* m) {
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
    if (anyBeyond) {
        report.setValue("frontier_voxels", double(frontierVoxels));
        report.setValue("frontier_voxels_remembered", double(frontierRemembered));
    }
    result.materialVoxels = writer.voxelCounts();
    return result;
}

} // namespace metamer
