// 3MF and VRML97 through the metamer binary: scenes expand multi-body files into one object per
// body (--merge-parts joins them), `metamer info MESH` lists the bodies, and broken or hostile
// files exit 1 naming the file and the problem, leaving nothing behind.
#include "CliTestUtil.h"

#include <gtest/gtest.h>
#include <zip.h>

#include <fstream>
#include <map>

using namespace metamer::test;

namespace {

const std::string kData = std::string(METAMER_TEST_DATA) + "/formats";

class FormatsCli : public ::testing::Test {
protected:
    void copy(const std::string& from, const std::string& to) {
        const fs::path dst = sandbox.path(to);
        if (dst.has_parent_path()) fs::create_directories(dst.parent_path());
        fs::copy_file(kData + "/" + from, dst, fs::copy_options::overwrite_existing);
    }

    void zipTo(const std::string& name, const std::map<std::string, std::string>& entries) {
        int err = 0;
        zip_t* z = zip_open(sandbox.path(name).c_str(), ZIP_CREATE | ZIP_TRUNCATE, &err);
        ASSERT_NE(z, nullptr);
        for (const auto& [entry, bytes] : entries)
            zip_file_add(z, entry.c_str(), zip_source_buffer(z, bytes.data(), bytes.size(), 0), 0);
        ASSERT_EQ(zip_close(z), 0);
    }

    /// A one-tetrahedron 3MF whose model text is changed by `edit`.
    void package(const std::string& name, const std::string& head, const std::string& attrs,
                 const std::string& firstX = "0", size_t padding = 0) {
        std::string model = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>" + head +
                            "<model unit=\"millimeter\" xmlns=\"http://schemas.microsoft.com/"
                            "3dmanufacturing/core/2015/02\" " +
                            attrs + "><resources>" + std::string(padding, ' ') +
                            "<object id=\"1\" type=\"model\"><mesh><vertices><vertex x=\"" +
                            firstX +
                            "\" y=\"0\" z=\"0\"/><vertex x=\"10\" y=\"0\" z=\"0\"/><vertex "
                            "x=\"0\" y=\"10\" z=\"0\"/><vertex x=\"0\" y=\"0\" z=\"10\"/>"
                            "</vertices><triangles><triangle v1=\"0\" v2=\"2\" v3=\"1\"/>"
                            "<triangle v1=\"0\" v2=\"1\" v3=\"3\"/><triangle v1=\"0\" v2=\"3\" "
                            "v3=\"2\"/><triangle v1=\"1\" v2=\"2\" v3=\"3\"/></triangles></mesh>"
                            "</object></resources><build><item objectid=\"1\"/></build></model>";
        zipTo(name, {{"_rels/.rels",
                      "<Relationships xmlns=\"http://schemas.openxmlformats.org/package/2006/"
                      "relationships\"><Relationship Target=\"/3D/3dmodel.model\" Id=\"r\" "
                      "Type=\"http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel\"/>"
                      "</Relationships>"},
                     {"3D/3dmodel.model", model}});
    }

    CliResult expectFailure(const std::vector<std::string>& args,
                            const std::vector<std::string>& parts) {
        const auto before = sandbox.files();
        const CliResult r = sandbox.run(args);
        EXPECT_TRUE(r.exited && r.exitCode == 1) << "expected exit 1, got " << r.describe();
        for (const auto& p : parts)
            EXPECT_TRUE(contains(r.err, p)) << "'" << p << "' not in: " << r.err;
        const auto extra = newFiles(before, sandbox.files());
        EXPECT_TRUE(extra.empty()) << "left behind: " << joinNames(extra);
        return r;
    }

    CliSandbox sandbox;
};

TEST_F(FormatsCli, SceneExpandsBuildItemsAndMergePartsJoinsThem) {
    copy("3mf/3mf-samples/multiple_cylinders.3mf", "cyl.3mf");
    sandbox.write("scene.json", R"({"objects": [{"mesh": "cyl.3mf"}]})");
    const auto results = sandbox.runAll(
        {{"voxelize", "scene.json", "--voxel", "0.5,0.5,0.5", "-o", "split.vdb"},
         {"voxelize", "scene.json", "--voxel", "0.5,0.5,0.5", "--merge-parts", "-o", "one.vdb"}});
    ASSERT_TRUE(results[0].exited && results[0].exitCode == 0) << results[0].describe();
    ASSERT_TRUE(results[1].exited && results[1].exitCode == 0) << results[1].describe();
    for (int k = 2; k <= 6; ++k)
        EXPECT_TRUE(
            contains(results[0].out + results[0].err, "cyl/Cylinder #" + std::to_string(k)));
    // 3MF's unit (mm) is kept: six 20 mm cylinders 21 mm apart make a print 62 mm wide.
    EXPECT_TRUE(contains(results[0].out + results[0].err, "62.00 x 41.00 x 20.00 mm"));
    EXPECT_FALSE(contains(results[1].out + results[1].err, "Cylinder"));
    EXPECT_TRUE(contains(results[1].out + results[1].err, "1  cyl "));
}

TEST_F(FormatsCli, VrmlSceneIsInMetresAndInlinesBecomeBodies) {
    copy("wrl/xj3d/parsetest/external/inlined_boxes.wrl", "ext/inlined_boxes.wrl");
    copy("wrl/xj3d/parsetest/external/relativeurl.wrl", "ext/relativeurl.wrl");
    copy("wrl/xj3d/parsetest/Appearance/vts.jpg", "Appearance/vts.jpg");
    const CliResult r = sandbox.run({"voxelize", "ext/relativeurl.wrl", "--scale", "0.001",
                                     "--voxel", "0.1,0.1,0.1", "-o", "out.vdb"});
    ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
    // Four boxes of 2 units: --scale 0.001 turns VRML's metres into 1 mm per unit.
    for (const char* name : {"relativeurl/Shape 1", "relativeurl/Shape 4"})
        EXPECT_TRUE(contains(r.out + r.err, name)) << r.out << r.err;
}

TEST_F(FormatsCli, InfoListsBodiesTrianglesTexturesAndColours) {
    copy("3mf/lib3mf/3mfbase9_ladybug.3mf", "ladybug.3mf");
    copy("wrl/choreonoid/AizuSpider/CHASSIS.wrl", "chassis.wrl");
    const auto results = sandbox.runAll({{"info", "ladybug.3mf"}, {"info", "chassis.wrl"}});
    ASSERT_TRUE(results[0].exited && results[0].exitCode == 0) << results[0].describe();
    EXPECT_TRUE(contains(results[0].out, "body 1 'object 4': 1860 triangles"));
    EXPECT_TRUE(contains(results[0].out, "1 textures (1860 textured triangles)"));
    EXPECT_TRUE(contains(results[0].out, "/3D/Texture/texture.png"));
    ASSERT_TRUE(results[1].exited && results[1].exitCode == 0) << results[1].describe();
    EXPECT_TRUE(contains(results[1].out, "bodies: 55"));
    EXPECT_TRUE(contains(results[1].out, "triangles: 2340 (0 textured)"));
}

TEST_F(FormatsCli, BrokenAndHostileFilesExitOneAndWriteNothing) {
    // Truncated zip.
    std::ifstream in(kData + "/3mf/lib3mf/Texture.3mf", std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    sandbox.write("cut.3mf", bytes.substr(0, bytes.size() / 2));
    // Zip bomb: 20 MiB of spaces inside the model, deflated about 1000 times.
    package("bomb.3mf", "", "", "0", size_t(20) << 20);
    // XXE.
    package("xxe.3mf", "<!DOCTYPE model [<!ENTITY e SYSTEM \"file:///etc/passwd\">]>", "");
    // An unknown required extension.
    package("req.3mf", "",
            "xmlns:s=\"http://schemas.microsoft.com/3dmanufacturing/slice/2015/07\" "
            "requiredextensions=\"s\"");
    package("nan.3mf", "", "", "nan");
    sandbox.write("nan.wrl",
                  "#VRML V2.0 utf8\nShape { geometry IndexedFaceSet { coord "
                  "Coordinate { point [ 0 0 0, 1 0 0, NaN 1 0 ] } coordIndex [ 0 1 2 ] } }\n");
    sandbox.write("oob.wrl",
                  "#VRML V2.0 utf8\nShape { geometry IndexedFaceSet { coord "
                  "Coordinate { point [ 0 0 0, 1 0 0, 0 1 0 ] } coordIndex [ 0 1 9 ] } }\n");
    sandbox.write("cycle.wrl", "#VRML V2.0 utf8\nDEF A Transform { children [ USE A ] }\n");
    copy("wrl/xj3d/parsetest/Appearance/missing-texture.wrl", "missing-texture.wrl");
    copy("wrl/xj3d/parsetest/Appearance/vts.jpg", "vts.jpg");
    const std::pair<const char*, std::vector<std::string>> cases[] = {
        {"cut.3mf", {"cut.3mf", "zip"}},
        {"bomb.3mf", {"bomb.3mf", "zip bomb"}},
        {"xxe.3mf", {"xxe.3mf", "DOCTYPE"}},
        {"req.3mf", {"req.3mf", "requires the 3MF extension", "slice"}},
        {"nan.3mf", {"nan.3mf", "NaN"}},
        {"nan.wrl", {"nan.wrl", "NaN"}},
        {"oob.wrl", {"oob.wrl", "coordIndex 2 is 9"}},
        {"cycle.wrl", {"cycle.wrl", "cyclic USE"}},
        {"missing-texture.wrl", {"missing-texture.wrl", "missing.jpg", "not found"}},
    };
    for (const auto& [file, parts] : cases) {
        SCOPED_TRACE(file);
        expectFailure({"voxelize", file, "--voxel", "0.5,0.5,0.5", "-o", "out.vdb"}, parts);
    }
    // With --missing-texture the missing image is replaced and the file voxelizes.
    const CliResult r =
        sandbox.run({"voxelize", "missing-texture.wrl", "--scale", "0.001", "--voxel",
                     "0.1,0.1,0.1", "--missing-texture", "1,0,1,1", "-o", "out.vdb"});
    EXPECT_TRUE(r.exited && r.exitCode == 0) << r.describe();
    EXPECT_TRUE(sandbox.exists("out.vdb"));
}

} // namespace
