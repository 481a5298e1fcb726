// The job geometry of a printer description: dpi from its voxel, layer thickness from its
// layer modes.
#include <metamer/core/Error.h>
#include <metamer/export/GcvfWriter.h>

#include <cmath>
#include <sstream>

namespace metamer {

GcvfOptions gcvfOptionsFor(const Printer& printer, double layerUm) {
    GcvfOptions o;
    auto dpi = [&](double mm) {
        const double d = std::round(25.4 / mm);
        if (!(d >= 1 && d <= 10000))
            throw UsageError("printer " + printer.name + ": a voxel of " + std::to_string(mm) +
                             " mm is no printer resolution (1..10000 dpi)");
        return int(d);
    };
    o.dpiX = dpi(printer.voxelSize.x);
    o.dpiY = dpi(printer.voxelSize.y);
    if (printer.layerModes.empty())
        throw UsageError("printer " + printer.name + ": no layer modes");
    // In whole nanometres (ConfigFile.xml's unit), so that 0.027 mm gives exactly 27 µm.
    auto um = [](const LayerMode& m) { return std::round(m.thicknessMm * 1e6) / 1000.0; };
    if (layerUm == 0) {
        o.layerUm = um(printer.layerModes.front());
    } else if (const LayerMode* mode = printer.layerMode(layerUm / 1000.0)) {
        o.layerUm = um(*mode);
    } else {
        std::string modes;
        for (const LayerMode& m : printer.layerModes) {
            std::ostringstream t;
            t << um(m);
            modes += (modes.empty() ? "" : ", ") + t.str() + " µm (" + m.name + ")";
        }
        std::ostringstream t;
        t << layerUm;
        throw UsageError("printer " + printer.name + " has no " + t.str() +
                         " µm layer mode; its modes: " + modes);
    }
    return o;
}

} // namespace metamer
