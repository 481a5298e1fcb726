// Characterisation targets: the tones, their CGATS tables and a printable layout.
#include <metamer/color/Chart.h>

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/core/Hash.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>

namespace metamer {

namespace {

namespace fs = std::filesystem;

/// A tone as integers of 1e-4 % so that equal tones compare equal whatever their arithmetic.
std::array<long long, 5> toneKey(const Tone& t) {
    std::array<long long, 5> k{};
    for (size_t i = 0; i < 5; ++i)
        k[i] = std::llround(t[i] * 1e6);
    return k;
}

} // namespace

std::vector<Tone> characterizationTones() {
    std::vector<Tone> tones;
    std::set<std::array<long long, 5>> seen;
    auto add = [&](const Tone& t) {
        if (seen.insert(toneKey(t)).second) tones.push_back(t);
    };
    const double grid[5] = {0.0, 0.25, 0.5, 0.75, 1.0};
    for (double c : grid)
        for (double m : grid)
            for (double y : grid)
                for (double k : grid)
                    for (double g : grid)
                        add({c, m, y, k, g});
    for (size_t colorant = 0; colorant < 4; ++colorant)
        for (int gi = 0; gi <= 10; ++gi)
            for (int hi = 0; hi <= 10; ++hi) {
                Tone t{0, 0, 0, 0, gi / 10.0};
                t[colorant] = hi / 10.0;
                add(t);
            }
    return tones;
}

std::vector<Tone> randomTones(size_t n, uint64_t seed) {
    std::vector<Tone> tones(n);
    for (size_t i = 0; i < n; ++i)
        for (size_t c = 0; c < 5; ++c) {
            const uint64_t h = mix64(mix64(mix64(seed) ^ uint64_t(i)) ^ uint64_t(c));
            // 10001 levels 0, 0.0001, …, 1 (0.01 % steps), both ends reachable.
            tones[i][c] = double(h % 10001u) / 10000.0;
        }
    return tones;
}

std::string formatPercent(double percent) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.4f", percent);
    std::string s = buf;
    while (!s.empty() && s.back() == '0')
        s.pop_back();
    if (!s.empty() && s.back() == '.') s.pop_back();
    if (s == "-0") s = "0";
    return s;
}

CgatsTable chartTable(const std::vector<Tone>& tones, const std::string& descriptor) {
    CgatsTable t;
    t.sheetType = "CTI1";
    t.properties = {
        {"DESCRIPTOR", descriptor}, {"ORIGINATOR", "metamer chart"}, {"COLOR_REP", "CMYK"}};
    t.fields = {"SAMPLE_ID", "CMYK_C", "CMYK_M", "CMYK_Y", "CMYK_K", "GAMMA"};
    t.rows.reserve(tones.size());
    for (size_t i = 0; i < tones.size(); ++i) {
        std::vector<std::string> row{std::to_string(i + 1)};
        for (double v : tones[i])
            row.push_back(formatPercent(100.0 * v));
        t.rows.push_back(std::move(row));
    }
    return t;
}

std::vector<Tone> tonesFromTable(const CgatsTable& table) {
    static const char* kColumns[5] = {"CMYK_C", "CMYK_M", "CMYK_Y", "CMYK_K", "GAMMA"};
    for (int c = 0; c < 4; ++c)
        if (!table.has(kColumns[c]))
            throw InputError(table.source + ": no column " + kColumns[c] +
                             " (a CMYK or CMYKγ target needs CMYK_C CMYK_M CMYK_Y CMYK_K)");
    const bool hasGamma = table.has("GAMMA");
    const bool hasId = table.has("SAMPLE_ID");
    std::vector<Tone> tones(table.rows.size());
    for (size_t r = 0; r < table.rows.size(); ++r)
        for (int c = 0; c < 5; ++c) {
            if (c == 4 && !hasGamma) continue;
            const double v = table.number(r, kColumns[c]);
            if (!(v >= 0.0 && v <= 100.0)) {
                const std::string id = hasId ? table.rows[r][size_t(table.column("SAMPLE_ID"))]
                                             : "row " + std::to_string(r + 1);
                throw InputError(table.source + ": sample " + id + ": " + kColumns[c] + " = " +
                                 table.rows[r][size_t(table.column(kColumns[c]))] +
                                 " is outside 0..100");
            }
            tones[r][size_t(c)] = v / 100.0;
        }
    return tones;
}

size_t patchesPerPlate(const ChartLayoutOptions& o) {
    const double pitch = o.patchMm + o.gapMm;
    const size_t cols = size_t(std::floor((o.trayXMm + o.gapMm) / pitch));
    const size_t rows = size_t(std::floor((o.trayYMm + o.gapMm) / pitch));
    return cols * rows;
}

namespace {

/// An axis-aligned box [x0, x1] × [y0, y1] × [0, h] as OBJ text, outward counter-clockwise.
std::string boxObj(double x0, double y0, double x1, double y1, double h) {
    std::string s = "# metamer chart patch (mm)\n";
    char line[128];
    for (int k = 0; k < 8; ++k) {
        std::snprintf(line, sizeof line, "v %.4f %.4f %.4f\n", (k & 1) ? x1 : x0, (k & 2) ? y1 : y0,
                      (k & 4) ? h : 0.0);
        s += line;
    }
    static const int quads[6][4] = {{1, 3, 4, 2}, {5, 6, 8, 7}, {1, 2, 6, 5},
                                    {3, 7, 8, 4}, {1, 5, 7, 3}, {2, 4, 8, 6}};
    for (const auto& q : quads) {
        std::snprintf(line, sizeof line, "f %d %d %d\nf %d %d %d\n", q[0], q[1], q[2], q[0], q[2],
                      q[3]);
        s += line;
    }
    return s;
}

// Every write, the close and the size checked (a full disk is an InputError with the reason).
void writeText(const fs::path& path, const std::string& text) {
    writeFileChecked(path.string(), text.data(), text.size(),
                     "write chart layout: " + path.string());
}

} // namespace

size_t writeChartLayout(const std::string& dir, const std::vector<Tone>& tones,
                        const ChartLayoutOptions& o) {
    if (!(o.patchMm >= 8.0) || !(o.gapMm >= 0.0) || !(o.thicknessMm > 0.0))
        throw UsageError("chart layout: patches need a side of at least 8 mm (the α "
                         "measurement illuminates 8 mm), a gap ≥ 0 and a thickness > 0");
    const size_t perPlate = patchesPerPlate(o);
    if (perPlate == 0) throw UsageError("chart layout: a patch does not fit on the tray");
    const double pitch = o.patchMm + o.gapMm;
    const size_t cols = size_t(std::floor((o.trayXMm + o.gapMm) / pitch));
    const size_t plates = (tones.size() + perPlate - 1) / perPlate;

    std::string folder = dir;
    while (folder.size() > 1 && folder.back() == '/')
        folder.pop_back();
    AtomicOutput out(folder, /*directory=*/true);
    const fs::path root = out.tempPath();
    fs::create_directories(root / "meshes");
    nlohmann::json layout = {{"format", "metamer chart layout"},
                             {"patch_mm", {o.patchMm, o.patchMm, o.thicknessMm}},
                             {"tray_mm", {o.trayXMm, o.trayYMm}},
                             {"patches", nlohmann::json::array()}};
    char name[64];
    for (size_t plate = 0; plate < plates; ++plate) {
        nlohmann::json scene = {{"scale", 1}, {"objects", nlohmann::json::array()}};
        for (size_t i = plate * perPlate; i < std::min(tones.size(), (plate + 1) * perPlate); ++i) {
            const size_t slot = i - plate * perPlate;
            const double x0 = double(slot % cols) * pitch, y0 = double(slot / cols) * pitch;
            std::snprintf(name, sizeof name, "patch-%04zu", i + 1);
            const std::string mesh = std::string("meshes/") + name + ".obj";
            writeText(root / mesh, boxObj(x0, y0, x0 + o.patchMm, y0 + o.patchMm, o.thicknessMm));
            nlohmann::json tone = nlohmann::json::array();
            for (double v : tones[i])
                tone.push_back(v);
            scene["objects"].push_back({{"mesh", mesh}, {"name", name}, {"cmykg", tone}});
            layout["patches"].push_back({{"sample_id", i + 1},
                                         {"plate", plate + 1},
                                         {"min_mm", {x0, y0, 0.0}},
                                         {"cmykg", tone}});
        }
        std::snprintf(name, sizeof name, "plate-%02zu.json", plate + 1);
        writeText(root / name, scene.dump(1) + "\n");
    }
    writeText(root / "layout.json", layout.dump(1) + "\n");
    out.commit();
    return plates;
}

} // namespace metamer
