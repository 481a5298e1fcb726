/// @file Printer.h
/// @brief A printer description: its materials (names, order, display colours, roles), its voxel
/// and its layer modes (docs/design.md §"Files between the stages"). The halftoner maps its five
/// outputs (C, M, Y, K, white) and the white → clear step onto the materials that carry those
/// roles.
///
/// JSON form (`metamer halftone --printer FILE`; docs/halftone.md), strict: unknown keys, wrong
/// types, duplicate names or colours and missing roles are errors naming the file and the key.
/// @code
/// {"name": "Stratasys J750",
///  "voxel_mm": [0.0423, 0.0847, 0.027],
///  "layer_modes": [{"name": "high-mix", "thickness_mm": 0.027}, ...],
///  "materials": [{"name": "VeroCY-V", "role": "cyan", "rgba": [0, 137, 166, 255]}, ...]}
/// @endcode
/// The repository's printers/ folder holds this default as j750.json and the J5 (300 × 300 dpi,
/// 18.75 µm layers) as j5.json; both are installed under share/metamer/printers/.
/// Material index i + 1 in voxels is materials[i] (0 is empty), so the order in the file is the
/// order of the indices.
#pragma once

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace metamer {

/// What the halftoner uses a material for. Materials without a role (e.g. support) may be listed
/// but are never placed by the halftoner.
enum class MaterialRole { None, Cyan, Magenta, Yellow, Black, White, Clear };

/// "cyan", …, "clear", "none".
const char* materialRoleName(MaterialRole role);

struct PrinterMaterial {
    std::string name; ///< e.g. "VeroCY-V"; GrabCAD's name for the resin
    MaterialRole role = MaterialRole::None;
    /// The material's colour in GrabCAD jobs (layer pixels and ConfigFile.xml) and previews:
    /// sRGB 0..255 and opacity 0..255.
    std::array<uint8_t, 4> rgba{};
};

/// A layer thickness the printer can build (the J750: 27 µm "high mix", 14 µm "high quality";
/// the J5: 18.75 µm).
struct LayerMode {
    std::string name;
    double thicknessMm = 0;
};

struct Printer {
    std::string name;
    glm::dvec3 voxelSize{0.0}; ///< mm (x, y, z)
    std::vector<LayerMode> layerModes;
    std::vector<PrinterMaterial> materials; ///< voxel index i + 1 is materials[i]

    /// The voxel index (1…) of the material with this role; 0 if none has it.
    uint8_t materialIndex(MaterialRole role) const;
    /// The layer mode of this thickness (mm, equal within 1e-6 relative); nullptr if none is.
    const LayerMode* layerMode(double thicknessMm) const;
    /// The JSON form above (round-trips through printerFromJson).
    nlohmann::json toJson() const;
};

/// The default: Stratasys J750, voxel 0.0423 × 0.0847 × 0.027 mm, layer modes 27 and 14 µm,
/// materials 1 C (VeroCY-V), 2 M (VeroMGT-V), 3 Y (VeroYL-V), 4 K (VeroBlack), 5 W
/// (VeroPureWht), 6 T (VeroClear), named and coloured as Stratasys' "Guide to Voxel Printing"
/// gives them: (0, 137, 166), (198, 0, 88), (240, 197, 0), (26, 26, 29), (240, 240, 240),
/// (227, 233, 253), all opaque (docs/export.md).
Printer defaultPrinter();

/// Parses the JSON form; `where` (a file name) prefixes every error. Requires the roles cyan,
/// magenta, yellow, black, white and clear exactly once each; at most 255 materials; unique
/// names and display colours; rgba ≠ (0, 0, 0, 0) (empty in a slice stack).
/// @throw InputError naming where, the key and the problem.
Printer printerFromJson(const nlohmann::json& j, const std::string& where);

/// Reads a printer description file. @throw InputError naming the file.
Printer readPrinter(const std::string& path);

} // namespace metamer
