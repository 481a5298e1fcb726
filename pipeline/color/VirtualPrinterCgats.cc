// `metamer simulate` as a library call: a target table in, a measurement table out.
#include <metamer/color/Chart.h>
#include <metamer/color/VirtualPrinter.h>

#include <tbb/parallel_for.h>

#include <cstdio>

namespace metamer {

namespace {

std::string fixed(double v, int decimals) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
    std::string s = buf;
    return s == "-0.0000" || s == "-0.00000" ? s.substr(1) : s;
}

/// A column of the target as its text, or "0" where the column is absent (GAMMA of a CMYK
/// target); SAMPLE_ID falls back to the row number.
std::string cell(const CgatsTable& t, size_t row, const std::string& field) {
    const int c = t.column(field);
    if (c >= 0) return t.rows[row][size_t(c)];
    return field == "SAMPLE_ID" ? std::to_string(row + 1) : "0";
}

} // namespace

CgatsTable simulateMeasurements(const CgatsTable& target, const VirtualPrinter& printer,
                                const SimulationOptions& options) {
    const std::vector<Tone> tones = tonesFromTable(target);
    std::vector<PatchMeasurement> measured(tones.size());
    tbb::parallel_for(size_t(0), tones.size(), [&](size_t i) {
        PatchMeasurement m = printer.measure(tones[i]);
        if (options.noiseXyz > 0 || options.noiseAlpha > 0)
            m = addMeasurementNoise(m, options.noiseXyz, options.noiseAlpha, uint64_t(i),
                                    options.seed);
        measured[i] = m;
    });

    const VirtualPrinterParams& p = printer.params();
    CgatsTable out;
    out.sheetType = "CTI3";
    out.properties = {
        {"DESCRIPTOR", "Metamer virtual printer " + p.name + " (synthetic), measured " +
                           (target.source.empty() ? std::string("target") : target.source)},
        {"ORIGINATOR", "metamer simulate"},
        {"DEVICE_CLASS", "OUTPUT"},
        {"COLOR_REP", "CMYK_XYZ"},
        {"ILLUMINANT", "D50"},
        {"OBSERVER", "2"},
        {"MEASUREMENT_GEOMETRY", "0/45"},
        {"METAMER_PRINTER", p.name},
        {"METAMER_NEAR_DEPTH_MM", fixed(p.nearDepthMm, 4)},
        {"METAMER_NOISE_XYZ", fixed(options.noiseXyz, 6)},
        {"METAMER_NOISE_ALPHA", fixed(options.noiseAlpha, 6)},
        {"METAMER_SEED", std::to_string(options.seed)},
    };
    if (!options.commandLine.empty())
        out.properties.push_back({"METAMER_COMMAND", options.commandLine});
    out.fields = {"SAMPLE_ID", "CMYK_C", "CMYK_M", "CMYK_Y", "CMYK_K", "GAMMA", "XYZ_X",
                  "XYZ_Y",     "XYZ_Z",  "LAB_L",  "LAB_A",  "LAB_B",  "ALPHA"};
    out.rows.reserve(tones.size());
    for (size_t i = 0; i < tones.size(); ++i) {
        std::vector<std::string> row;
        for (size_t f = 0; f < 6; ++f)
            row.push_back(cell(target, i, out.fields[f]));
        for (double v : measured[i].xyz)
            row.push_back(fixed(v, 4));
        for (double v : measured[i].lab)
            row.push_back(fixed(v, 4));
        row.push_back(fixed(measured[i].alpha, 5));
        out.rows.push_back(std::move(row));
    }
    return out;
}

} // namespace metamer
