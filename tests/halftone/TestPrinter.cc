// Printer descriptions: the default J750 set, JSON round trips, and strict errors.
#include <metamer/core/Error.h>
#include <metamer/halftone/Printer.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

namespace metamer {
namespace {

using nlohmann::json;

std::string errorOf(const json& j) {
    try {
        printerFromJson(j, "p.json");
    } catch (const InputError& e) {
        return e.what();
    }
    return "";
}

TEST(Printer, DefaultIsTheJ750Set) {
    const Printer p = defaultPrinter();
    ASSERT_EQ(p.materials.size(), 6u);
    const MaterialRole order[6] = {MaterialRole::Cyan,  MaterialRole::Magenta, MaterialRole::Yellow,
                                   MaterialRole::Black, MaterialRole::White,   MaterialRole::Clear};
    for (int i = 0; i < 6; ++i)
        EXPECT_EQ(p.materialIndex(order[i]), i + 1);
    EXPECT_EQ(p.materialIndex(MaterialRole::None), 0);
    EXPECT_DOUBLE_EQ(p.voxelSize.z, 0.027);
    ASSERT_EQ(p.layerModes.size(), 2u);
    EXPECT_DOUBLE_EQ(p.layerModes[0].thicknessMm, 0.027);
    EXPECT_DOUBLE_EQ(p.layerModes[1].thicknessMm, 0.014);
}

TEST(Printer, JsonRoundTripAndFile) {
    Printer p = defaultPrinter();
    p.materials.push_back({"SUP706", MaterialRole::None, {1, 2, 3, 255}});
    std::swap(p.materials[0], p.materials[3]); // order is the file's
    const Printer q = printerFromJson(p.toJson(), "x");
    EXPECT_EQ(q.toJson(), p.toJson());
    EXPECT_EQ(q.materialIndex(MaterialRole::Black), 1);
    EXPECT_EQ(q.materialIndex(MaterialRole::Cyan), 4);

    const std::string path = ::testing::TempDir() + "printer_test.json";
    std::ofstream(path) << p.toJson().dump(2);
    EXPECT_EQ(readPrinter(path).toJson(), p.toJson());
    std::ofstream(path) << "{\"name\": ";
    try {
        readPrinter(path);
        FAIL();
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
    }
    std::remove(path.c_str());
    EXPECT_THROW(readPrinter(path), InputError);
}

TEST(Printer, StrictErrors) {
    const json good = defaultPrinter().toJson();
    json j = good;
    j["materails"] = j["materials"];
    EXPECT_NE(errorOf(j).find("did you mean 'materials'"), std::string::npos) << errorOf(j);

    j = good;
    j["materials"][2]["role"] = "yelow";
    EXPECT_NE(errorOf(j).find("materials[2].role"), std::string::npos) << errorOf(j);

    j = good;
    j["materials"].erase(5); // no clear
    EXPECT_NE(errorOf(j).find("role clear"), std::string::npos) << errorOf(j);

    j = good;
    j["materials"][1]["rgba"] = j["materials"][0]["rgba"];
    EXPECT_NE(errorOf(j).find("materials[1].rgba"), std::string::npos) << errorOf(j);

    j = good;
    j["materials"][1]["rgba"] = {0, 0, 0, 0};
    EXPECT_NE(errorOf(j).find("empty"), std::string::npos) << errorOf(j);

    j = good;
    j["materials"][1]["rgba"] = {0, 300, 0, 255};
    EXPECT_NE(errorOf(j).find("0..255"), std::string::npos) << errorOf(j);

    j = good;
    j["materials"][4]["role"] = "cyan";
    EXPECT_NE(errorOf(j).find("second material with role cyan"), std::string::npos) << errorOf(j);

    j = good;
    j["voxel_mm"] = {0.04, -1, 0.027};
    EXPECT_NE(errorOf(j).find("voxel_mm"), std::string::npos) << errorOf(j);

    j = good;
    j["layer_modes"][0].erase("thickness_mm");
    EXPECT_NE(errorOf(j).find("layer_modes[0]"), std::string::npos) << errorOf(j);

    j = good;
    j["materials"][3]["name"] = j["materials"][0]["name"];
    EXPECT_NE(errorOf(j).find("listed twice"), std::string::npos) << errorOf(j);
}

} // namespace
} // namespace metamer
