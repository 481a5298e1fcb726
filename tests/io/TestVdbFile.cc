// VdbFile: the checked VDB writer equals openvdb::io::File byte for byte, and fails loudly on a
// full device; the pre-scan accepts what OpenVDB writes and refuses damaged copies before
// OpenVDB allocates by their declared sizes.
#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/io/SurfaceVolume.h>
#include <metamer/io/VdbFile.h>

#include <openvdb/io/File.h>
#include <openvdb/io/Stream.h>
#include <openvdb/openvdb.h>

#include <gtest/gtest.h>

#include <sys/resource.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

namespace metamer {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

void spill(const fs::path& p, const std::string& bytes) {
    std::ofstream out(p, std::ios::binary);
    out << bytes;
}

struct TempDir {
    TempDir() {
        std::string t = (fs::temp_directory_path() / "metamer-vdbfile-XXXXXX").string();
        if (!::mkdtemp(t.data())) throw std::runtime_error("mkdtemp");
        path = t;
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
    fs::path path;
};

/// Grids of every value type the scan walks in depth, with tiles, leaves, a half-float grid,
/// an instance and a type it does not walk (a point index grid would need points; a string
/// grid is not registered, so a Vec3I grid and a double grid stand in).
openvdb::GridPtrVec sampleGrids() {
    openvdb::initialize();
    std::mt19937 rng(5);
    auto f = openvdb::FloatGrid::create(0.5f);
    f->setName("float");
    auto b = openvdb::BoolGrid::create(false);
    b->setName("bool");
    auto i = openvdb::Int32Grid::create(0);
    i->setName("int32");
    auto v = openvdb::Vec3SGrid::create(openvdb::Vec3s(0));
    v->setName("vec3s");
    auto d = openvdb::DoubleGrid::create(0.0);
    d->setName("double");
    auto h = openvdb::FloatGrid::create(0.0f);
    h->setName("half");
    h->setSaveFloatAsHalf(true);
    auto m = openvdb::MaskGrid::create();
    m->setName("mask");
    for (int n = 0; n < 1200; ++n) {
        const openvdb::Coord c(int(rng() % 90) - 20, int(rng() % 60), int(rng() % 40) - 7);
        const float x = float(rng() % 1000) / 7.0f;
        f->tree().setValue(c, x);
        b->tree().setValue(c, (n & 1) != 0);
        i->tree().setValue(c, n);
        v->tree().setValue(c, openvdb::Vec3s(x, -x, 1));
        d->tree().setValue(c, double(x) * 3);
        h->tree().setValue(c, x);
        m->tree().setValueOn(c);
    }
    f->tree().addTile(1, openvdb::Coord(800, 0, 0), 2.0f, true);
    i->tree().addTile(2, openvdb::Coord(4096, 4096, 0), 7, true);
    auto inst = f->copyGrid(); // shares the tree: written as an instance
    inst->setName("instance");
    f->setTransform(openvdb::math::Transform::createLinearTransform(0.25));
    v->setTransform(printTransform({0.1, 0.2, 0.3}, {1, 2, 3}));
    return {f, b, i, v, d, h, m, inst};
}

openvdb::MetaMap sampleMeta() {
    openvdb::MetaMap meta;
    meta.insertMeta("metamer:format", openvdb::StringMetadata("test"));
    meta.insertMeta("n", openvdb::Int32Metadata(7));
    meta.insertMeta("v", openvdb::Vec3DMetadata(openvdb::Vec3d(1, 2, 3)));
    return meta;
}

TEST(VdbFile, WriterEqualsOpenVdbFileByteForByte) {
    TempDir dir;
    const auto grids = sampleGrids();
    const auto meta = sampleMeta();
    {
        openvdb::io::File file((dir.path / "a.vdb").string());
        file.write(grids, meta);
        file.close();
    }
    makeVdbUuidDeterministic((dir.path / "a.vdb").string());
    writeVdbFile((dir.path / "b.vdb").string(), (dir.path / "b.vdb").string(), grids, meta);
    const std::string a = slurp(dir.path / "a.vdb"), b = slurp(dir.path / "b.vdb");
    ASSERT_GT(a.size(), 10000u);
    EXPECT_TRUE(a == b);
}

TEST(VdbFile, WriterReportsAFullDevice) {
    // /dev/full accepts the open and fails every write with ENOSPC.
    if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
    const auto grids = sampleGrids();
    try {
        writeVdbFile("out.vdb", "/dev/full", grids, sampleMeta());
        FAIL() << "no error on a full device";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("out.vdb"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("No space left"), std::string::npos) << e.what();
    }
    try {
        writeFileChecked("/dev/full", "abc", 3, "write report: r.json");
        FAIL() << "no error on a full device";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("write report: r.json"), std::string::npos);
        EXPECT_NE(std::string(e.what()).find("No space left"), std::string::npos) << e.what();
    }
}

TEST(VdbFile, ScanAcceptsWhatOpenVdbWritesAndAllOfItReads) {
    TempDir dir;
    const fs::path p = dir.path / "a.vdb";
    writeVdbFile(p.string(), p.string(), sampleGrids(), sampleMeta());
    EXPECT_NO_THROW(checkVdbFile(p.string()));
    EXPECT_NO_THROW(checkVdbFile(p.string(), /*forDelayedLoading=*/true));
    // Also a file without grid offsets (openvdb::io::Stream).
    const fs::path q = dir.path / "stream.vdb";
    {
        std::ofstream os(q, std::ios::binary);
        openvdb::io::Stream(os).write(sampleGrids(), sampleMeta());
    }
    EXPECT_NO_THROW(checkVdbFile(q.string()));
}

/// Every truncation and a set of single-byte changes: the scan either refuses the copy, or
/// OpenVDB reads all of it (full and delayed loading) without growing the address space by more
/// than a bound (RLIMIT_AS would be simpler but applies to the whole test process).
TEST(VdbFile, ScanRefusesDamagedCopiesBeforeOpenVdbAllocates) {
    TempDir dir;
    const fs::path p = dir.path / "a.vdb";
    writeVdbFile(p.string(), p.string(), sampleGrids(), sampleMeta());
    const std::string good = slurp(p);
    int refused = 0, read = 0;
    std::mt19937 rng(22);
    for (int n = 0; n < 200; ++n) {
        std::string bad = good;
        if (n < 60) {
            bad.resize(size_t(rng() % good.size()));
        } else {
            const size_t at = rng() % bad.size();
            const unsigned char values[] = {0x00, 0xff, 0x7f, 0x80, (unsigned char)(rng())};
            bad[at] = char(values[rng() % 5]);
        }
        const fs::path q = dir.path / ("m" + std::to_string(n) + ".vdb");
        spill(q, bad);
        bool ok = true;
        try {
            checkVdbFile(q.string(), /*forDelayedLoading=*/true);
        } catch (const InputError& e) {
            ok = false;
            ++refused;
            const std::string what = e.what();
            EXPECT_NE(what.find(q.string()), std::string::npos) << what;
            EXPECT_LT(what.size(), 600u) << what;
        }
        if (ok) {
            // What the scan let through must read, or fail with an exception, within bounds.
            ++read;
            for (const bool delay : {false, true}) {
                try {
                    openvdb::io::File file(q.string());
                    file.open(delay);
                    auto grids = file.getGrids();
                    for (auto& g : *grids)
                        (void)g->memUsage();
                    if (delay)
                        for (auto& g : *grids)
                            if (auto f = openvdb::gridPtrCast<openvdb::FloatGrid>(g))
                                for (auto it = f->tree().cbeginLeaf(); it; ++it)
                                    (void)it->getValue(0);
                } catch (const openvdb::Exception&) {
                }
            }
        }
        fs::remove(q);
    }
    EXPECT_GT(refused, 80);
    EXPECT_GT(read, 10);
    // The process must not have grown by gigabytes reading 200 copies of a 100 KB file.
    struct rusage usage {};
    getrusage(RUSAGE_SELF, &usage);
    EXPECT_LT(usage.ru_maxrss, 1500L * 1024) << "peak RSS " << usage.ru_maxrss << " KiB";
}

TEST(VdbFile, RefusalsNameTheFileAndStayShort) {
    TempDir dir;
    const fs::path p = dir.path / "a.vdb";
    writeVdbFile(p.string(), p.string(), sampleGrids(), sampleMeta());
    std::string bad = slurp(p);
    // The first grid's type name length, after the header, the file metadata and the grid
    // count and name: declare 1.4 GB.
    const size_t name = bad.find("float");
    ASSERT_NE(name, std::string::npos);
    const uint32_t huge = 1400000000u;
    std::memcpy(&bad[name + 5], &huge, 4);
    spill(dir.path / "b.vdb", bad);
    try {
        checkVdbFile((dir.path / "b.vdb").string());
        FAIL() << "accepted a 1.4 GB type name";
    } catch (const InputError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("b.vdb"), std::string::npos) << what;
        EXPECT_NE(what.find("1400000000"), std::string::npos) << what;
        EXPECT_LT(what.size(), 400u);
    }
}

} // namespace
} // namespace metamer

namespace metamer {
namespace {

// Inputs the fuzzer (tests/fuzz, scripts/fuzz.sh) found: each made OpenVDB crash or allocate
// gigabytes before it was fixed; each must now be refused by the scan.
TEST(VdbFile, FuzzRegressionsAreRefused) {
    const fs::path dir = fs::path(METAMER_SOURCE_DIR) / "tests/fuzz/regressions/vdb";
    int n = 0;
    for (const auto& e : fs::directory_iterator(dir)) {
        SCOPED_TRACE(e.path().string());
        EXPECT_THROW(checkVdbFile(e.path().string(), /*forDelayedLoading=*/true), InputError);
        ++n;
    }
    EXPECT_GE(n, 1);
}

} // namespace
} // namespace metamer
