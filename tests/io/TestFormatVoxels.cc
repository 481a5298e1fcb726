// Voxels from the 3MF and VRML readers: colour transfer against the source texture (a real
// textured 3MF), and the same textured model written as OBJ+MTL, VRML97 and 3MF giving the same
// voxels and colours through three independent readers.
#include "../../pipeline/voxelize/TriangleBvh.h"

#include <metamer/color/ColorMath.h>
#include <metamer/io/MeshReader.h>
#include <metamer/io/TextureSampler.h>
#include <metamer/voxelize/Voxelize.h>

#include <OpenImageIO/imageio.h>
#include <glm/geometric.hpp>
#include <gtest/gtest.h>
#include <zip.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace fs = std::filesystem;
using namespace metamer;

namespace {

const std::string kData = std::string(METAMER_TEST_DATA) + "/formats";

double srgbToLinear(double s) {
    return s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4);
}

/// sRGB (0..1) → CIELAB D50, through the sRGB → XYZ (D50, Bradford-adapted) matrix of ICC.
glm::dvec3 srgbToLab(const glm::dvec3& rgb) {
    const glm::dvec3 l(srgbToLinear(rgb.r), srgbToLinear(rgb.g), srgbToLinear(rgb.b));
    const glm::dvec3 xyz(0.4360747 * l.r + 0.3850649 * l.g + 0.1430804 * l.b,
                         0.2225045 * l.r + 0.7168786 * l.g + 0.0606169 * l.b,
                         0.0139322 * l.r + 0.0971045 * l.g + 0.7141733 * l.b);
    return xyzToLab(xyz * 100.0);
}

struct Image {
    int width = 0, height = 0, channels = 0;
    std::vector<float> pixels;
    /// Nearest texel at uv (v = 0 the bottom row), wrapping.
    glm::dvec3 nearest(glm::dvec2 uv) const {
        const double u = uv.x - std::floor(uv.x), v = uv.y - std::floor(uv.y);
        const int i = std::min(width - 1, int(u * width));
        const int j = std::min(height - 1, int((1.0 - v) * height));
        const float* p = &pixels[(size_t(j) * size_t(width) + size_t(i)) * size_t(channels)];
        return {p[0], p[1], p[2]};
    }
};

Image readImage(const std::string& path) {
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = OIIO::ImageInput::open(path, &config);
    EXPECT_TRUE(in) << path;
    Image im;
    if (!in) return im;
    im.width = in->spec().width;
    im.height = in->spec().height;
    im.channels = in->spec().nchannels;
    im.pixels.resize(size_t(im.width) * size_t(im.height) * size_t(im.channels));
    EXPECT_TRUE(in->read_image(0, 0, 0, im.channels, OIIO::TypeDesc::FLOAT, im.pixels.data()));
    return im;
}

SurfaceVolume voxelizeParts(std::vector<MeshPart> parts, double voxel) {
    std::vector<VoxelizeObject> objects;
    for (auto& p : parts) {
        VoxelizeObject o;
        o.name = p.name;
        o.source = p.sourceFile;
        o.mesh = std::move(p);
        objects.push_back(std::move(o));
    }
    VoxelizeSettings s;
    s.voxelSize = glm::dvec3(voxel);
    TextureSampler textures;
    return voxelize(objects, s, textures);
}

// The ladybug of lib3mf's tests: 1860 triangles, all textured from one 939 × 420 RGBA PNG.
// Every surface voxel's colour is compared with the texel at the closest point of the mesh
// (brute force over all triangles), the texel the voxel maps to.
TEST(FormatVoxels, ThreeMfTextureTransfersWithinOneDeltaE) {
    const auto parts = readMesh(kData + "/3mf/lib3mf/3mfbase9_ladybug.3mf");
    ASSERT_EQ(parts.size(), 1u);
    const MeshPart mesh = parts[0];
    const Image tex = readImage(mesh.textures.at(0).path);
    ASSERT_EQ(tex.width, 939);
    const SurfaceVolume vol = voxelizeParts(parts, 0.08);
    auto color = vol.color->getConstAccessor();
    double sum = 0;
    size_t n = 0;
    for (auto it = vol.surface->cbeginValueOn(); it; ++it) {
        const openvdb::Coord c = it.getCoord();
        const glm::dvec3 p = vol.originMm + (glm::dvec3(c.x(), c.y(), c.z()) + 0.5) * vol.voxelSize;
        double best = 1e300;
        glm::dvec2 uv(0.0);
        for (size_t f = 0; f < mesh.triangles.size(); ++f) {
            const auto& t = mesh.triangles[f];
            const glm::dvec3 w = detail::closestPointBarycentric(
                p, mesh.positions[t[0]], mesh.positions[t[1]], mesh.positions[t[2]]);
            const glm::dvec3 q = w.x * mesh.positions[t[0]] + w.y * mesh.positions[t[1]] +
                                 w.z * mesh.positions[t[2]];
            const double d = glm::dot(q - p, q - p);
            if (d < best) {
                best = d;
                uv = w.x * glm::dvec2(mesh.cornerTexcoords[3 * f]) +
                     w.y * glm::dvec2(mesh.cornerTexcoords[3 * f + 1]) +
                     w.z * glm::dvec2(mesh.cornerTexcoords[3 * f + 2]);
            }
        }
        const openvdb::Vec3s v = color.getValue(c);
        sum += deltaE2000(srgbToLab({v.x(), v.y(), v.z()}), srgbToLab(tex.nearest(uv)));
        ++n;
    }
    ASSERT_GT(n, 5000u);
    const double mean = sum / double(n);
    RecordProperty("mean_delta_e00", std::to_string(mean));
    EXPECT_LE(mean, 1.0) << n << " surface voxels";
}

// ---- One model, three formats ----

class SameModel : public ::testing::Test {
protected:
    void SetUp() override {
        mDir = fs::temp_directory_path() / ("metamer-same-model-" + std::to_string(::getpid()));
        fs::create_directories(mDir);
        // An 8 × 8 RGB texture of distinct colours, rows top first.
        std::vector<unsigned char> px(8 * 8 * 3);
        for (int j = 0; j < 8; ++j)
            for (int i = 0; i < 8; ++i) {
                unsigned char* p = &px[size_t(j * 8 + i) * 3];
                p[0] = (unsigned char)(30 * i + 10);
                p[1] = (unsigned char)(30 * j + 10);
                p[2] = (unsigned char)(((i + j) % 2) * 200 + 20);
            }
        auto out = OIIO::ImageOutput::create((mDir / "tex.png").string());
        ASSERT_TRUE(out->open((mDir / "tex.png").string(),
                              OIIO::ImageSpec(8, 8, 3, OIIO::TypeDesc::UINT8)));
        ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, px.data()));
        out->close();
    }
    void TearDown() override {
        std::error_code ec;
        fs::remove_all(mDir, ec);
    }

    /// The cube [2, 12]³ mm: corner k has x = bit 0, y = bit 1, z = bit 2; faces outward.
    static glm::dvec3 corner(int k, double scale) {
        return glm::dvec3(k & 1 ? 12 : 2, k & 2 ? 12 : 2, k & 4 ? 12 : 2) * scale;
    }
    static constexpr int kQuads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                         {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};

    std::string writeObj() {
        std::ostringstream obj;
        obj << "mtllib cube.mtl\nusemtl tex\n";
        for (int k = 0; k < 8; ++k) {
            const glm::dvec3 p = corner(k, 1.0);
            obj << "v " << p.x << " " << p.y << " " << p.z << "\n";
        }
        obj << "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n";
        for (const auto& q : kQuads)
            obj << "f " << q[0] + 1 << "/1 " << q[1] + 1 << "/2 " << q[2] + 1 << "/3 " << q[3] + 1
                << "/4\n";
        std::ofstream(mDir / "cube.obj") << obj.str();
        std::ofstream(mDir / "cube.mtl") << "newmtl tex\nKd 1 1 1\nmap_Kd tex.png\n";
        return (mDir / "cube.obj").string();
    }

    std::string writeVrml() {
        std::ostringstream w;
        w << "#VRML V2.0 utf8\nShape { appearance Appearance { texture ImageTexture { url "
             "\"tex.png\" } }\ngeometry IndexedFaceSet { coord Coordinate { point [";
        for (int k = 0; k < 8; ++k) {
            const glm::dvec3 p = corner(k, 0.001); // VRML is in metres
            w << p.x << " " << p.y << " " << p.z << ", ";
        }
        w << "] }\ntexCoord TextureCoordinate { point [ 0 0, 1 0, 1 1, 0 1 ] }\ncoordIndex [";
        for (const auto& q : kQuads)
            w << q[0] << " " << q[1] << " " << q[2] << " " << q[3] << " -1 ";
        w << "]\ntexCoordIndex [";
        for (int f = 0; f < 6; ++f)
            w << "0 1 2 3 -1 ";
        w << "] } }\n";
        std::ofstream(mDir / "cube.wrl") << w.str();
        return (mDir / "cube.wrl").string();
    }

    std::string write3mf() {
        std::ostringstream m;
        m << "<?xml version=\"1.0\" encoding=\"UTF-8\"?><model unit=\"millimeter\" "
             "xmlns=\"http://schemas.microsoft.com/3dmanufacturing/core/2015/02\" "
             "xmlns:m=\"http://schemas.microsoft.com/3dmanufacturing/material/2015/02\">"
             "<resources><m:texture2d id=\"1\" path=\"/3D/Texture/tex.png\" "
             "contenttype=\"image/png\"/><m:texture2dgroup id=\"2\" texid=\"1\"><m:tex2coord "
             "u=\"0\" v=\"0\"/><m:tex2coord u=\"1\" v=\"0\"/><m:tex2coord u=\"1\" v=\"1\"/>"
             "<m:tex2coord u=\"0\" v=\"1\"/></m:texture2dgroup><object id=\"3\" type=\"model\">"
             "<mesh><vertices>";
        for (int k = 0; k < 8; ++k) {
            const glm::dvec3 p = corner(k, 1.0);
            m << "<vertex x=\"" << p.x << "\" y=\"" << p.y << "\" z=\"" << p.z << "\"/>";
        }
        m << "</vertices><triangles>";
        for (const auto& q : kQuads)
            m << "<triangle v1=\"" << q[0] << "\" v2=\"" << q[1] << "\" v3=\"" << q[2]
              << "\" pid=\"2\" p1=\"0\" p2=\"1\" p3=\"2\"/><triangle v1=\"" << q[0] << "\" v2=\""
              << q[2] << "\" v3=\"" << q[3] << "\" pid=\"2\" p1=\"0\" p2=\"2\" p3=\"3\"/>";
        m << "</triangles></mesh></object></resources><build><item objectid=\"3\"/></build>"
             "</model>";
        std::ifstream png(mDir / "tex.png", std::ios::binary);
        const std::string pngBytes((std::istreambuf_iterator<char>(png)),
                                   std::istreambuf_iterator<char>());
        const std::map<std::string, std::string> entries = {
            {"_rels/.rels",
             "<?xml version=\"1.0\" encoding=\"UTF-8\"?><Relationships xmlns=\"http://schemas."
             "openxmlformats.org/package/2006/relationships\"><Relationship Target=\"/3D/"
             "3dmodel.model\" Id=\"r0\" Type=\"http://schemas.microsoft.com/3dmanufacturing/"
             "2013/01/3dmodel\"/></Relationships>"},
            {"3D/3dmodel.model", m.str()},
            {"3D/Texture/tex.png", pngBytes}};
        const std::string path = (mDir / "cube.3mf").string();
        int err = 0;
        zip_t* z = zip_open(path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &err);
        for (const auto& [name, bytes] : entries)
            zip_file_add(z, name.c_str(), zip_source_buffer(z, bytes.data(), bytes.size(), 0), 0);
        EXPECT_EQ(zip_close(z), 0);
        return path;
    }

    fs::path mDir;
};

TEST_F(SameModel, ObjVrmlAnd3mfGiveTheSameVoxelsAndColours) {
    const auto obj = readMesh(writeObj());
    auto wrl = readMesh(writeVrml());
    for (auto& p : wrl)
        for (auto& v : p.positions)
            v *= 1000.0; // metres → mm, as the scene layer does
    const auto tmf = readMesh(write3mf());
    const SurfaceVolume a = voxelizeParts(obj, 0.25);
    const SurfaceVolume b = voxelizeParts(wrl, 0.25);
    const SurfaceVolume c = voxelizeParts(tmf, 0.25);
    for (const SurfaceVolume* other : {&b, &c}) {
        ASSERT_EQ(other->dims, a.dims);
        ASSERT_EQ(other->surface->activeVoxelCount(), a.surface->activeVoxelCount());
        auto ca = a.color->getConstAccessor();
        auto co = other->color->getConstAccessor();
        auto so = other->surface->getConstAccessor();
        double worst = 0;
        for (auto it = a.surface->cbeginValueOn(); it; ++it) {
            ASSERT_TRUE(so.isValueOn(it.getCoord()));
            const openvdb::Vec3s d = ca.getValue(it.getCoord()) - co.getValue(it.getCoord());
            worst = std::max({worst, double(std::fabs(d.x())), double(std::fabs(d.y())),
                              double(std::fabs(d.z()))});
        }
        // Positions in metres × 1000 differ from mm in the last bits; nothing more.
        EXPECT_LT(worst, 1e-4);
    }
    // The texture is really sampled: the surface shows many colours.
    std::set<std::array<float, 3>> colours;
    auto ca = a.color->getConstAccessor();
    for (auto it = a.surface->cbeginValueOn(); it; ++it) {
        const auto v = ca.getValue(it.getCoord());
        colours.insert({v.x(), v.y(), v.z()});
    }
    EXPECT_GT(colours.size(), 100u);
}

} // namespace

namespace {

// A timing, not a check: run with --gtest_also_run_disabled_tests and METAMER_BENCH_DIR holding
// s.obj, s.3mf and s.wrl (the same mesh; docs/benchmarks.md says how they were made). Prints
// the best of five readMesh() times of each.
TEST(FormatVoxels, DISABLED_ReadTimesAgainstObj) {
    const char* dir = std::getenv("METAMER_BENCH_DIR");
    if (!dir) GTEST_SKIP() << "METAMER_BENCH_DIR is not set";
    for (const char* name : {"s.obj", "s.3mf", "s.wrl"}) {
        double best = 1e9;
        size_t tris = 0;
        for (int r = 0; r < 5; ++r) {
            const auto t0 = std::chrono::steady_clock::now();
            const auto parts = readMesh(std::string(dir) + "/" + name);
            best = std::min(
                best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
            tris = parts.at(0).triangles.size();
        }
        std::printf("%s: %zu triangles, best of 5: %.3f s\n", name, tris, best);
    }
}

} // namespace
