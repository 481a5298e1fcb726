// Printer descriptions: the default J750 and strict JSON reading. Strictness matters here: a
// misspelt role or a missing material would silently print the wrong colours.
#include <metamer/halftone/Printer.h>

#include <metamer/core/Error.h>
#include <metamer/core/Registry.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace metamer {
namespace {

using nlohmann::json;

const std::vector<std::string> sTopKeys = {"name", "voxel_mm", "layer_modes", "materials"};
const std::vector<std::string> sMaterialKeys = {"name", "role", "rgba"};
const std::vector<std::string> sModeKeys = {"name", "thickness_mm"};
const std::vector<std::string> sRoleNames = {"none",  "cyan",  "magenta", "yellow",
                                             "black", "white", "clear"};

[[noreturn]] void fail(const std::string& where, const std::string& path, const std::string& what) {
    throw InputError("read printer: " + where + ": " + (path.empty() ? "" : path + ": ") + what);
}

void checkKeys(const json& o, const std::vector<std::string>& known, const std::string& where,
               const std::string& path) {
    for (auto it = o.begin(); it != o.end(); ++it)
        if (std::find(known.begin(), known.end(), it.key()) == known.end())
            fail(where, path, "unknown key '" + it.key() + "'" + didYouMean(it.key(), known));
}

const json& require(const json& o, const char* key, const std::string& where,
                    const std::string& path) {
    if (!o.contains(key)) fail(where, path, std::string("missing \"") + key + "\"");
    return o.at(key);
}

std::string requireString(const json& o, const char* key, const std::string& where,
                          const std::string& path) {
    const json& v = require(o, key, where, path);
    if (!v.is_string() || v.get<std::string>().empty())
        fail(where, path + "." + key, "expected a non-empty string");
    return v.get<std::string>();
}

double positive(const json& v, const std::string& where, const std::string& path) {
    if (!v.is_number() || !std::isfinite(v.get<double>()) || !(v.get<double>() > 0))
        fail(where, path, "expected a positive number (mm)");
    return v.get<double>();
}

PrinterMaterial readMaterial(const json& m, const std::string& where, const std::string& path) {
    if (!m.is_object()) fail(where, path, "expected an object with name, role and rgba");
    checkKeys(m, sMaterialKeys, where, path);
    PrinterMaterial out;
    out.name = requireString(m, "name", where, path);
    if (m.contains("role")) {
        const json& r = m.at("role");
        const std::string role = r.is_string() ? r.get<std::string>() : "";
        const auto it = std::find(sRoleNames.begin(), sRoleNames.end(), role);
        if (it == sRoleNames.end())
            fail(where, path + ".role",
                 "expected one of none, cyan, magenta, yellow, black, white, clear" +
                     (role.empty() ? std::string()
                                   : ", not '" + role + "'" + didYouMean(role, sRoleNames)));
        out.role = MaterialRole(it - sRoleNames.begin());
    }
    const json& c = require(m, "rgba", where, path);
    if (!c.is_array() || c.size() != 4)
        fail(where, path + ".rgba", "expected an array of 4 integers 0..255");
    for (size_t k = 0; k < 4; ++k) {
        if (!c[k].is_number_integer() || c[k].get<long>() < 0 || c[k].get<long>() > 255)
            fail(where, path + ".rgba", "expected an array of 4 integers 0..255");
        out.rgba[k] = uint8_t(c[k].get<long>());
    }
    if (out.rgba == std::array<uint8_t, 4>{0, 0, 0, 0})
        fail(where, path + ".rgba", "(0, 0, 0, 0) means empty in a slice stack; use another");
    return out;
}

} // namespace

const char* materialRoleName(MaterialRole role) {
    return sRoleNames[size_t(role)].c_str();
}

uint8_t Printer::materialIndex(MaterialRole role) const {
    for (size_t i = 0; i < materials.size(); ++i)
        if (materials[i].role == role) return uint8_t(i + 1);
    return 0;
}

const LayerMode* Printer::layerMode(double thicknessMm) const {
    for (const LayerMode& m : layerModes)
        if (std::abs(m.thicknessMm - thicknessMm) <= 1e-6 * m.thicknessMm) return &m;
    return nullptr;
}

json Printer::toJson() const {
    json j;
    j["name"] = name;
    j["voxel_mm"] = {voxelSize.x, voxelSize.y, voxelSize.z};
    j["layer_modes"] = json::array();
    for (const auto& m : layerModes)
        j["layer_modes"].push_back({{"name", m.name}, {"thickness_mm", m.thicknessMm}});
    j["materials"] = json::array();
    for (const auto& m : materials)
        j["materials"].push_back({{"name", m.name},
                                  {"role", materialRoleName(m.role)},
                                  {"rgba", {m.rgba[0], m.rgba[1], m.rgba[2], m.rgba[3]}}});
    return j;
}

Printer defaultPrinter() {
    Printer p;
    p.name = "Stratasys J750";
    p.voxelSize = glm::dvec3(0.0423, 0.0847, 0.027);
    p.layerModes = {{"high-mix", 0.027}, {"high-quality", 0.014}};
    // Names and reference colours as Stratasys' "Guide to Voxel Printing" gives them (opaque:
    // GrabCAD tells materials apart by these colours in the layer images).
    p.materials = {{"VeroCY-V", MaterialRole::Cyan, {0, 137, 166, 255}},
                   {"VeroMGT-V", MaterialRole::Magenta, {198, 0, 88, 255}},
                   {"VeroYL-V", MaterialRole::Yellow, {240, 197, 0, 255}},
                   {"VeroBlack", MaterialRole::Black, {26, 26, 29, 255}},
                   {"VeroPureWht", MaterialRole::White, {240, 240, 240, 255}},
                   {"VeroClear", MaterialRole::Clear, {227, 233, 253, 255}}};
    return p;
}

Printer printerFromJson(const json& j, const std::string& where) {
    if (!j.is_object())
        fail(where, "",
             "expected a JSON object with name, voxel_mm, layer_modes, "
             "materials");
    checkKeys(j, sTopKeys, where, "");
    Printer p;
    p.name = requireString(j, "name", where, "");

    const json& v = require(j, "voxel_mm", where, "");
    if (!v.is_array() || v.size() != 3) fail(where, "voxel_mm", "expected 3 positive numbers (mm)");
    for (int a = 0; a < 3; ++a)
        p.voxelSize[a] = positive(v[size_t(a)], where, "voxel_mm");

    const json& modes = require(j, "layer_modes", where, "");
    if (!modes.is_array() || modes.empty())
        fail(where, "layer_modes", "expected a non-empty array of {name, thickness_mm}");
    for (size_t i = 0; i < modes.size(); ++i) {
        const std::string path = "layer_modes[" + std::to_string(i) + "]";
        if (!modes[i].is_object()) fail(where, path, "expected an object {name, thickness_mm}");
        checkKeys(modes[i], sModeKeys, where, path);
        LayerMode m;
        m.name = requireString(modes[i], "name", where, path);
        m.thicknessMm =
            positive(require(modes[i], "thickness_mm", where, path), where, path + ".thickness_mm");
        p.layerModes.push_back(m);
    }

    const json& mats = require(j, "materials", where, "");
    if (!mats.is_array() || mats.empty() || mats.size() > 255)
        fail(where, "materials", "expected an array of 1 to 255 materials");
    std::set<std::string> names;
    std::set<std::array<uint8_t, 4>> colours;
    for (size_t i = 0; i < mats.size(); ++i) {
        const std::string path = "materials[" + std::to_string(i) + "]";
        PrinterMaterial m = readMaterial(mats[i], where, path);
        if (!names.insert(m.name).second)
            fail(where, path + ".name", "'" + m.name + "' is listed twice");
        if (!colours.insert(m.rgba).second)
            fail(where, path + ".rgba",
                 "the same display colour as an earlier material; slices "
                 "could not tell them apart");
        if (m.role != MaterialRole::None && p.materialIndex(m.role))
            fail(where, path + ".role",
                 std::string("a second material with role ") + materialRoleName(m.role));
        p.materials.push_back(m);
    }
    for (int r = int(MaterialRole::Cyan); r <= int(MaterialRole::Clear); ++r)
        if (!p.materialIndex(MaterialRole(r)))
            fail(where, "materials",
                 std::string("no material has the role ") + materialRoleName(MaterialRole(r)) +
                     " (the halftoner needs cyan, magenta, yellow, black, white and clear)");
    return p;
}

Printer readPrinter(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError("read printer: " + path + ": cannot open the file");
    std::ostringstream text;
    text << in.rdbuf();
    json j;
    try {
        j = json::parse(text.str());
    } catch (const json::exception& e) {
        throw InputError("read printer: " + path + ": invalid JSON: " + e.what());
    }
    return printerFromJson(j, path);
}

} // namespace metamer
