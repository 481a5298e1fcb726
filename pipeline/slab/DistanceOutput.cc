// The distance stage as a whole (DistanceOutput.h): SliceStream → volume.vdb or slice stack.
#include <metamer/slab/DistanceOutput.h>

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/core/Progress.h>
#include <metamer/io/SliceStackWriter.h>
#include <metamer/io/VdbFile.h>

#include <openvdb/openvdb.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>

namespace metamer {

namespace {

/// Collects slices into the four grids of volume.vdb, 8 slices (one leaf layer) at a time.
class VolumeBuilder {
public:
    VolumeBuilder(const SurfaceVolume& v, const PayloadTable& payloads)
        : mVolume(v), mPayloads(payloads) {
        mDistance = openvdb::FloatGrid::create(0.0f);
        mObject = openvdb::Int32Grid::create(0);
        mColor = openvdb::Vec3SGrid::create(openvdb::Vec3s(0.0f));
        mAlpha = openvdb::FloatGrid::create(0.0f);
        if (!payloads.tone.empty())
            for (auto& g : mTone)
                g = openvdb::FloatGrid::create(0.0f);
    }

    void add(const Slice& s) {
        const size_t n = size_t(s.width) * size_t(s.height);
        if (mSlab.empty()) {
            mSlab.assign(8, Slice());
            mSlabZ0 = s.z - (s.z & 7);
        }
        if (s.z - mSlabZ0 >= 8) flush();
        Slice& dst = mSlab[size_t(s.z - mSlabZ0)];
        dst.z = s.z;
        dst.width = s.width;
        dst.height = s.height;
        dst.object.assign(s.object.begin(), s.object.begin() + long(n));
        dst.distance.assign(s.distance.begin(), s.distance.begin() + long(n));
        dst.payload.assign(s.payload.begin(), s.payload.begin() + long(n));
        mFilled = true;
    }

    void flush() {
        if (!mFilled) {
            mSlabZ0 += 8;
            return;
        }
        const int32_t W = mVolume.dims.x, H = mVolume.dims.y;
        const int32_t bw = (W + 7) / 8, bh = (H + 7) / 8;
        struct Leaves {
            openvdb::FloatTree::LeafNodeType* distance = nullptr;
            openvdb::Int32Tree::LeafNodeType* object = nullptr;
            openvdb::Vec3STree::LeafNodeType* color = nullptr;
            openvdb::FloatTree::LeafNodeType* alpha = nullptr;
            std::array<openvdb::FloatTree::LeafNodeType*, 5> tone{};
        };
        const bool tones = mTone[0] != nullptr;
        std::vector<Leaves> leaves(size_t(bw) * size_t(bh));
        // Low priority: the pool's threads take these tasks only when the stream has none.
        mArena.execute([&] {
            tbb::parallel_for(0, bw * bh, [&](int b) {
                const int32_t bx = b % bw, by = b / bw;
                const openvdb::Coord origin(bx * 8, by * 8, mSlabZ0);
                Leaves& l = leaves[size_t(b)];
                for (int dz = 0; dz < 8; ++dz) {
                    const Slice& s = mSlab[size_t(dz)];
                    if (s.object.empty() || s.z != mSlabZ0 + dz) continue;
                    for (int y = by * 8; y < std::min(H, by * 8 + 8); ++y)
                        for (int x = bx * 8; x < std::min(W, bx * 8 + 8); ++x) {
                            const size_t p = size_t(y) * size_t(W) + size_t(x);
                            if (!s.object[p]) continue;
                            if (!l.object) {
                                l.distance = new openvdb::FloatTree::LeafNodeType(origin, 0.0f);
                                l.object = new openvdb::Int32Tree::LeafNodeType(origin, 0);
                                l.color = new openvdb::Vec3STree::LeafNodeType(
                                    origin, openvdb::Vec3s(0.0f));
                                l.alpha = new openvdb::FloatTree::LeafNodeType(origin, 0.0f);
                                if (tones)
                                    for (auto& t : l.tone)
                                        t = new openvdb::FloatTree::LeafNodeType(origin, 0.0f);
                            }
                            const openvdb::Index off =
                                openvdb::Index(((x & 7) << 6) | ((y & 7) << 3) | dz);
                            const glm::vec4& c = mPayloads.rgba[s.payload[p]];
                            l.distance->setValueOn(off, s.distance[p]);
                            l.object->setValueOn(off, s.object[p]);
                            l.color->setValueOn(off, openvdb::Vec3s(c.r, c.g, c.b));
                            l.alpha->setValueOn(off, c.a);
                            if (tones)
                                for (size_t t = 0; t < 5; ++t)
                                    l.tone[t]->setValueOn(off, mPayloads.tone[s.payload[p]][t]);
                        }
                }
            });
        });
        for (Leaves& l : leaves) {
            if (!l.object) continue;
            mDistance->tree().addLeaf(l.distance);
            mObject->tree().addLeaf(l.object);
            mColor->tree().addLeaf(l.color);
            mAlpha->tree().addLeaf(l.alpha);
            if (tones)
                for (size_t t = 0; t < 5; ++t)
                    mTone[t]->tree().addLeaf(l.tone[t]);
        }
        for (Slice& s : mSlab)
            s.object.clear();
        mFilled = false;
        mSlabZ0 += 8;
    }

    void write(const std::string& path, const std::string& commandLine) {
        flush();
        openvdb::GridPtrVec grids;
        const std::pair<openvdb::GridBase::Ptr, const char*> named[] = {
            {mDistance, "distance"}, {mObject, "object"}, {mColor, "color"}, {mAlpha, "alpha"}};
        for (const auto& [g, name] : named) {
            g->setName(name);
            g->setTransform(mVolume.transform);
            grids.push_back(g);
        }
        for (size_t t = 0; t < 5 && mTone[0]; ++t) {
            mTone[t]->setName(kToneGridNames[t]);
            mTone[t]->setTransform(mVolume.transform);
            grids.push_back(mTone[t]);
        }
        mDistance->insertMeta("units", openvdb::StringMetadata("mm"));
        openvdb::MetaMap meta;
        meta.insertMeta("metamer:format", openvdb::StringMetadata("volume"));
        meta.insertMeta("metamer:command_line", openvdb::StringMetadata(commandLine));
        meta.insertMeta("metamer:voxel_size_mm",
                        openvdb::Vec3DMetadata(openvdb::Vec3d(
                            mVolume.voxelSize.x, mVolume.voxelSize.y, mVolume.voxelSize.z)));
        meta.insertMeta("metamer:origin_mm",
                        openvdb::Vec3DMetadata(openvdb::Vec3d(
                            mVolume.originMm.x, mVolume.originMm.y, mVolume.originMm.z)));
        meta.insertMeta("metamer:dims", openvdb::Vec3IMetadata(openvdb::Vec3i(
                                            mVolume.dims.x, mVolume.dims.y, mVolume.dims.z)));
        AtomicOutput out(path);
        writeVdbFile(path, out.tempPath(), grids, meta);
        out.commit();
    }

    /// Bytes the grids being built hold: a volume.vdb is kept in memory until it is written.
    uint64_t memoryBytes() const {
        uint64_t bytes =
            mDistance->memUsage() + mObject->memUsage() + mColor->memUsage() + mAlpha->memUsage();
        for (const auto& g : mTone)
            if (g) bytes += g->memUsage();
        return bytes;
    }

private:
    const SurfaceVolume& mVolume;
    const PayloadTable& mPayloads;
    openvdb::FloatGrid::Ptr mDistance, mAlpha;
    openvdb::Int32Grid::Ptr mObject;
    openvdb::Vec3SGrid::Ptr mColor;
    std::array<openvdb::FloatGrid::Ptr, 5> mTone; // tone_c … tone_gamma, if the surface has them
    std::vector<Slice> mSlab;
    int32_t mSlabZ0 = 0;
    bool mFilled = false;
    tbb::task_arena mArena{tbb::task_arena::automatic, 1, tbb::task_arena::priority::low};
};

/// Overlaps output with computing: a writer thread consumes slices (EXR encoding, VDB leaf
/// building) in z order while the caller computes the next ones; a few reused buffers bound
/// the memory to (depth + 1) slices. One consumer in order keeps the bytes deterministic.
class SlicePipeline {
public:
    SlicePipeline(std::function<void(const Slice&)> consume, size_t depth)
        : mConsume(std::move(consume)), mBuffers(depth + 1) {
        for (Slice& s : mBuffers)
            mFree.push_back(&s);
        mThread = std::thread([this] { work(); });
    }
    ~SlicePipeline() {
        if (mThread.joinable()) {
            {
                std::lock_guard<std::mutex> lock(mMutex);
                mClosed = true;
            }
            mChanged.notify_all();
            mThread.join();
        }
    }

    /// A free buffer to fill (waits while every buffer is queued or being consumed).
    Slice& acquire() {
        std::unique_lock<std::mutex> lock(mMutex);
        mChanged.wait(lock, [&] { return !mFree.empty() || mError; });
        rethrow(lock);
        Slice* s = mFree.front();
        mFree.pop_front();
        return *s;
    }
    /// Queues a buffer from acquire() for the consumer.
    void submit(Slice& s) {
        {
            std::lock_guard<std::mutex> lock(mMutex);
            mFull.push_back(&s);
        }
        mChanged.notify_all();
    }
    /// Gives back a buffer from acquire() unused.
    void release(Slice& s) {
        {
            std::lock_guard<std::mutex> lock(mMutex);
            mFree.push_front(&s);
        }
        mChanged.notify_all();
    }
    /// Waits until every queued slice is consumed; rethrows the consumer's error.
    void finish() {
        {
            std::lock_guard<std::mutex> lock(mMutex);
            mClosed = true;
        }
        mChanged.notify_all();
        mThread.join();
        if (mError) std::rethrow_exception(mError);
    }
    /// Seconds the consumer spent consuming.
    double busySeconds() const { return mBusy; }

private:
    void work() {
        // The slices are the critical path: the consumer's thread yields the cores to the
        // stream's while both have work (Linux nice values are per thread), and catches up
        // while the stream waits for a free buffer. Same work, same bytes.
        setpriority(PRIO_PROCESS, id_t(syscall(SYS_gettid)), 10);
        std::unique_lock<std::mutex> lock(mMutex);
        while (true) {
            mChanged.wait(lock, [&] { return !mFull.empty() || mClosed; });
            if (mFull.empty()) return;
            Slice* s = mFull.front();
            mFull.pop_front();
            lock.unlock();
            const auto t0 = std::chrono::steady_clock::now();
            try {
                if (!mError) mConsume(*s);
            } catch (...) {
                std::lock_guard<std::mutex> guard(mMutex);
                mError = std::current_exception();
            }
            mBusy += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            lock.lock();
            mFree.push_back(s);
            mChanged.notify_all();
        }
    }
    void rethrow(std::unique_lock<std::mutex>& lock) {
        if (!mError) return;
        const std::exception_ptr e = mError;
        lock.unlock();
        std::rethrow_exception(e);
    }

    std::function<void(const Slice&)> mConsume;
    std::vector<Slice> mBuffers;
    std::deque<Slice*> mFree, mFull;
    std::mutex mMutex;
    std::condition_variable mChanged;
    std::exception_ptr mError;
    bool mClosed = false;
    double mBusy = 0;
    std::thread mThread;
};

} // namespace

DistanceOutputResult writeDistances(const std::string& input, const std::string& output,
                                    bool toStack, const SliceStreamOptions& options,
                                    const std::string& commandLine) {
    using Clock = std::chrono::steady_clock;
    auto since = [](Clock::time_point t) {
        return std::chrono::duration<double>(Clock::now() - t).count();
    };
    DistanceOutputResult result;
    // The layout only (metadata, grid descriptors): the stream reads the grids itself, one
    // at a time, and holds none of them.
    const SurfaceVolume layout = readSurfaceVolumeLayout(input);
    if (options.zBegin >= layout.dims.z)
        throw InputError(input + " has " + std::to_string(layout.dims.z) +
                         " slices; the range starts at slice " + std::to_string(options.zBegin));

    auto t0 = Clock::now();
    // The stream's checks of the surface do not all name the file; a damaged surface.vdb's
    // refusal must.
    std::unique_ptr<SliceStream> streamPtr;
    try {
        streamPtr = std::make_unique<SliceStream>(input, options);
    } catch (const InputError& e) {
        const std::string m = e.what();
        if (m.find(input) != std::string::npos) throw;
        throw InputError(input + ": " + m);
    }
    SliceStream& stream = *streamPtr;
    result.readSeconds = stream.readSeconds();
    result.distanceSeconds = since(t0) - result.readSeconds;
    const SurfaceVolume& volume = stream.volume();
    const PayloadTable& payloads = stream.payloads();
    const bool tones = !payloads.tone.empty();

    std::unique_ptr<SliceStackWriter> stack;
    std::unique_ptr<VolumeBuilder> builder;
    if (toStack) {
        std::vector<SliceChannel> channels{{"object", true}, {"distance", false}, {"R", false},
                                           {"G", false},     {"B", false},        {"A", false}};
        if (tones)
            for (const char* name : kToneGridNames)
                channels.push_back({name, false});
        stack = std::make_unique<SliceStackWriter>(output, volume.dims, volume.voxelSize,
                                                   volume.originMm, channels, commandLine);
    } else {
        builder = std::make_unique<VolumeBuilder>(volume, payloads);
    }

    Progress progress("distance", uint64_t(stream.zEnd() - stream.zBegin()));
    uint64_t owned = 0;
    // The consumer, on the writer thread: payload channels per voxel, then the file.
    std::vector<std::vector<float>> channels(tones ? 9 : 4);
    auto consume = [&](const Slice& slice) {
        const size_t n = size_t(slice.width) * size_t(slice.height);
        for (size_t p = 0; p < n; ++p)
            owned += slice.object[p] != 0;
        if (!stack) {
            builder->add(slice);
            return;
        }
        for (auto& c : channels)
            c.assign(n, 0.0f);
        for (size_t p = 0; p < n; ++p) {
            const uint32_t i = slice.payload[p];
            if (i == kNoPayload) continue;
            const glm::vec4& c = payloads.rgba[i];
            channels[0][p] = c.r;
            channels[1][p] = c.g;
            channels[2][p] = c.b;
            channels[3][p] = c.a;
            if (tones)
                for (size_t t = 0; t < 5; ++t)
                    channels[4 + t][p] = payloads.tone[i][t];
        }
        std::vector<const void*> planes{slice.object.data(), slice.distance.data()};
        for (const auto& c : channels)
            planes.push_back(c.data());
        stack->writeSlice(slice.z, planes);
    };
    SlicePipeline pipeline(consume, /*depth=*/2);
    while (true) {
        Slice& slice = pipeline.acquire();
        t0 = Clock::now();
        const bool more = stream.next(slice);
        result.distanceSeconds += since(t0);
        if (!more) {
            pipeline.release(slice);
            break;
        }
        pipeline.submit(slice);
        progress.advance();
    }
    pipeline.finish();
    progress.finish();
    result.outputSeconds = pipeline.busySeconds();
    t0 = Clock::now();
    if (stack) {
        stack->finish();
    } else {
        builder->write(output, commandLine);
        result.volumeMemoryBytes = builder->memoryBytes();
    }
    result.outputSeconds += since(t0);

    result.zBegin = stream.zBegin();
    result.zEnd = stream.zEnd();
    result.dims = volume.dims;
    result.ownedVoxels = owned;
    result.surfaceVoxels = payloads.size();
    result.streamMemoryBytes = stream.memoryBytes();
    return result;
}

} // namespace metamer
