// Wavefront OBJ + MTL.
//
// Read: `v x y z` (also `v x y z w`, w ignored) and the de-facto vertex colour extension
// `v x y z r g b`; `vt u [v [w]]`; `f`/`fo` with `v`, `v/t`, `v//n`, `v/t/n` corners and
// negative (relative) indices; `mtllib` (several files, names with spaces); `usemtl`.
// Ignored: normals (fuze.obj's face normal indices point past its zero `vn` lines, so they are
// not even checked), groups and objects (one part per file), smoothing groups, lines, points
// and free-form geometry.
//
// MTL: `newmtl`, `Kd` → Material::baseColor RGB, `d` → baseColor A, `map_Kd [options] file`
// → the texture (file names may hold spaces; `\` separators are read as `/`; `-clamp on` gives
// ClampToEdge, other options are ignored with a warning where they would change the result).
// `Tr` is ignored on purpose: exporters disagree whether it means transparency (1 - d, the
// spec) or opacity (MeshLab writes `Tr 1.000000` for opaque materials, see fuze.obj.mtl).
// Kd multiplies map_Kd, as the MTL spec says: a file that writes Kd 0.8 beside a texture
// prints it 20% darker, which is what the file states. A missing MTL file is an InputError like
// a missing texture, and with MeshReadOptions::missingTextureColor its materials take that colour.
//
// Vertex colours are 0..1; a file whose vertex colours exceed 1 is read as 0..255 (some
// exporters write bytes). Vertices without colour in a file where others have one are white.
//
// No mtllib: Keenan Crane's models (spot, blub) ship `NAME_triangulated.obj` beside
// `NAME_texture.png` with no MTL; their READMEs say the texture map is the unit square.
// For an OBJ that has `vt` but neither `mtllib` nor `usemtl` we look beside it for, in order,
// STEM.png, STEM_texture.png, then PREFIX_texture.png for each prefix of STEM that ends before
// an '_' (longest first): spot_triangulated.obj → spot_texture.png. Nothing found: no texture.
//
// OBJ's texture convention is v = 0 at the bottom row of the image (TextureRef::flipV false).
//
// Why not OpenMesh's OBJ reader (probed on the third-party meshes of the shared data set): it
// keeps one material per face only as a quantised face colour plus a texture index, so several
// untextured materials cannot be told apart and `d` is lost; it reads `d` and `Tr` into one
// value; `map_Kd .\name.jpg` is kept verbatim; `v nan 0 0` drops the vertex, shifting every
// later index; an index that overflows int silently drops the corner; faces with a repeated
// corner lose texcoord alignment; and it cannot report line numbers.
#include "ReaderSupport.h"

#include <metamer/core/Log.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>

namespace metamer {
namespace detail {

namespace fs = std::filesystem;

namespace {

struct MtlMaterial {
    std::string name;
    glm::vec3 kd{1.0f};
    float d = 1.0f;
    std::string mapKd;      ///< as written, options removed
    std::string mapKdWhere; ///< "spider.mtl line 7", for messages
    TextureWrap wrap = TextureWrap::Repeat;
    fs::path baseDir; ///< the MTL file's folder, which map_Kd is relative to
};

/// Splits "map_Kd -s 1 1 1 -clamp on my file.png" into its options and the file name, which
/// is the rest of the line after the last option (so names keep their inner spaces).
std::string parseMapOptions(std::string_view rest, TextureWrap& wrap, std::string& ignored) {
    static const std::map<std::string, int, std::less<>> sFixedArgs = {
        {"-blendu", 1}, {"-blendv", 1}, {"-cc", 1},      {"-clamp", 1}, {"-mm", 2},
        {"-texres", 1}, {"-bm", 1},     {"-imfchan", 1}, {"-type", 1},  {"-boost", 1}};
    static const std::set<std::string, std::less<>> sVectorArgs = {"-o", "-s", "-t"};
    auto nextToken = [&](std::string_view& s) {
        s = trim(s);
        size_t end = 0;
        while (end < s.size() && s[end] != ' ' && s[end] != '\t')
            ++end;
        const std::string_view token = s.substr(0, end);
        s.remove_prefix(end);
        return token;
    };
    std::string_view s = trim(rest);
    while (!s.empty() && s[0] == '-') {
        std::string_view probe = s;
        const std::string_view option = nextToken(probe);
        if (const auto it = sFixedArgs.find(option); it != sFixedArgs.end()) {
            std::string_view value;
            for (int i = 0; i < it->second; ++i)
                value = nextToken(probe);
            if (option == "-clamp") {
                if (equalsNoCase(value, "on")) wrap = TextureWrap::ClampToEdge;
            } else if (option != "-blendu" && option != "-blendv" && option != "-texres" &&
                       option != "-bm" && option != "-type" && option != "-imfchan") {
                ignored += (ignored.empty() ? "" : ", ") + std::string(option);
            }
        } else if (sVectorArgs.count(option)) {
            // 1 to 3 numbers; only non-default values change the lookup.
            const double neutral = option == "-s" ? 1.0 : 0.0;
            for (int i = 0; i < 3; ++i) {
                std::string_view look = probe;
                const std::string_view token = nextToken(look);
                double value;
                if (!parseNumber(token, value)) break;
                if (value != neutral && option != "-t")
                    ignored += (ignored.empty() ? "" : ", ") + std::string(option);
                probe = look;
            }
        } else {
            break; // not an option: a file name that starts with '-'
        }
        s = trim(probe);
    }
    return std::string(trim(s));
}

void parseMtl(const std::string& meshPath, const fs::path& mtlPath, const std::string& mtlName,
              std::vector<MtlMaterial>& out) {
    const std::string mtlPathString = mtlPath.string(); // TextLines keeps a reference
    const std::string text = readWholeFile(mtlPathString);
    TextLines lines(text, mtlPathString);
    std::string_view line;
    std::vector<std::string_view> tokens;
    MtlMaterial* current = nullptr;
    auto fail = [&](const std::string& what) {
        failMesh(meshPath, "material library '" + mtlName + "' line " +
                               std::to_string(lines.lineNumber()) + ": " + what);
    };
    while (lines.next(line)) {
        line = trim(line);
        if (line.empty() || line[0] == '#') continue;
        splitTokens(line, tokens);
        const std::string_view key = tokens[0];
        const std::string_view rest = trim(line.substr(key.size()));
        if (equalsNoCase(key, "newmtl")) {
            if (rest.empty()) fail("newmtl without a name");
            out.push_back({});
            current = &out.back();
            current->name = std::string(rest);
            current->baseDir = mtlPath.parent_path();
            continue;
        }
        if (!current) continue; // statements before the first newmtl describe nothing
        if (equalsNoCase(key, "Kd")) {
            if (tokens.size() > 1 &&
                (equalsNoCase(tokens[1], "spectral") || equalsNoCase(tokens[1], "xyz"))) {
                logWarning("read mesh: " + meshPath + ": material '" + current->name + "': Kd " +
                           std::string(tokens[1]) + " is not supported; using white");
                continue;
            }
            double c[3];
            if (tokens.size() != 2 && tokens.size() != 4) fail("Kd needs 1 or 3 numbers");
            for (size_t i = 1; i < tokens.size(); ++i)
                if (!parseNumber(tokens[i], c[i - 1]) || !std::isfinite(c[i - 1]) || c[i - 1] < 0)
                    fail("Kd: '" + std::string(tokens[i]) + "' is not a colour component >= 0");
            if (tokens.size() == 2) c[1] = c[2] = c[0];
            current->kd = glm::vec3(float(c[0]), float(c[1]), float(c[2]));
        } else if (equalsNoCase(key, "d")) {
            size_t i = 1;
            if (i < tokens.size() && equalsNoCase(tokens[i], "-halo")) ++i;
            double d;
            if (i + 1 != tokens.size() || !parseNumber(tokens[i], d) || !(d >= 0 && d <= 1))
                fail("d needs one number in 0..1 (the material's opacity)");
            current->d = float(d);
        } else if (equalsNoCase(key, "map_Kd")) {
            std::string ignored;
            TextureWrap wrap = TextureWrap::Repeat;
            const std::string name = parseMapOptions(rest, wrap, ignored);
            if (name.empty()) fail("map_Kd without a file name");
            if (!ignored.empty())
                logWarning("read mesh: " + meshPath + ": material '" + current->name +
                           "': map_Kd options " + ignored + " are not supported and ignored");
            current->mapKd = name;
            current->wrap = wrap;
            current->mapKdWhere = mtlName + " line " + std::to_string(lines.lineNumber());
        }
        // Tr is ignored on purpose (see the file comment); so is everything else.
    }
}

/// Keenan Crane's convention for an OBJ without MTL (see the file comment).
std::optional<fs::path> findConventionalTexture(const fs::path& objPath) {
    const fs::path dir = objPath.parent_path();
    const std::string stem = objPath.stem().string();
    std::vector<std::string> candidates = {stem + ".png", stem + "_texture.png"};
    for (size_t cut = stem.rfind('_'); cut != std::string::npos && cut > 0;
         cut = stem.rfind('_', cut - 1))
        candidates.push_back(stem.substr(0, cut) + "_texture.png");
    std::error_code ec;
    for (const auto& name : candidates)
        if (fs::is_regular_file(dir / name, ec)) return dir / name;
    return std::nullopt;
}

constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();

} // namespace

MeshPart readObjFile(const std::string& path, const MeshReadOptions& options) {
    const std::string text = readWholeFile(path);
    const fs::path objPath(path);
    const fs::path baseDir = objPath.parent_path();

    MeshPart part;
    part.name = objPath.stem().string();
    part.sourceFile = path;

    std::vector<glm::vec4> rawColors; // w = 1 where the vertex has a colour
    bool anyColor = false;
    float maxColor = 0;
    size_t maxColorLine = 0;
    std::vector<glm::vec2> texcoords;
    std::vector<glm::uvec3> triTexcoords; // indices into texcoords per triangle, kNone if none
    std::vector<int32_t> triMaterial;

    std::vector<MtlMaterial> library;
    bool sawMtllib = false, sawUsemtl = false, libraryMissing = false;
    std::map<std::string, int> partMaterialOf; // usemtl name → index in part.materials
    std::map<int, size_t> mtlOfPartMaterial;   // part material → library entry
    int currentMaterial = -1;

    // Positive indices may point forward (OpenMesh and others read vertices first), so they
    // are checked at the end against the final counts; the line of the largest is kept.
    uint64_t maxVertexRef = 0, maxTexcoordRef = 0;
    size_t maxVertexRefLine = 0, maxTexcoordRefLine = 0;
    size_t unknownStatements = 0;

    TextLines lines(text, path);
    std::string_view raw;
    std::string joined;
    std::vector<std::string_view> tokens;
    std::vector<uint32_t> corners, cornerTex;

    auto resolve = [&](std::string_view token, size_t count, uint64_t& maxRef, size_t& maxLine,
                       const char* what) -> uint32_t {
        int64_t index;
        if (!parseInteger(token, index))
            failMeshLine(path, lines.lineNumber(),
                         std::string("'") + std::string(token) + "' is not a " + what + " index");
        if (index == 0)
            failMeshLine(path, lines.lineNumber(),
                         std::string(what) + " index 0 (OBJ counts from 1)");
        if (index < 0) {
            if (uint64_t(-index) > count)
                failMeshLine(path, lines.lineNumber(),
                             "relative " + std::string(what) + " index " + std::to_string(index) +
                                 ", but only " + std::to_string(count) + " are defined so far");
            return uint32_t(int64_t(count) + index);
        }
        if (uint64_t(index) >= kNone)
            failMeshLine(path, lines.lineNumber(), std::string(what) + " index too large");
        if (uint64_t(index) > maxRef) {
            maxRef = uint64_t(index);
            maxLine = lines.lineNumber();
        }
        return uint32_t(index - 1);
    };

    while (lines.next(raw)) {
        std::string_view line = raw;
        if (!line.empty() && line.back() == '\\') { // OBJ's line continuation
            joined.assign(line.substr(0, line.size() - 1));
            while (!joined.empty() && lines.next(raw)) {
                joined += ' ';
                if (!raw.empty() && raw.back() == '\\') {
                    joined.append(raw.substr(0, raw.size() - 1));
                } else {
                    joined.append(raw);
                    break;
                }
            }
            line = joined;
        }
        if (const size_t hash = line.find('#'); hash != std::string_view::npos)
            line = line.substr(0, hash);
        line = trim(line);
        if (line.empty()) continue;
        splitTokens(line, tokens);
        const std::string_view key = tokens[0];

        if (key == "v") {
            const size_t n = tokens.size() - 1;
            if (n != 3 && n != 4 && n != 6)
                failMeshLine(path, lines.lineNumber(),
                             "'v' needs x y z, x y z w, or x y z r g b; found " +
                                 std::to_string(n) + " numbers");
            double x[6];
            for (size_t i = 0; i < n; ++i)
                if (!parseNumber(tokens[i + 1], x[i]) || !std::isfinite(x[i]))
                    failMeshLine(path, lines.lineNumber(),
                                 "'" + std::string(tokens[i + 1]) + "' is not a finite number");
            part.positions.emplace_back(x[0], x[1], x[2]);
            if (n == 6) {
                for (int i = 3; i < 6; ++i) {
                    if (x[i] < 0) failMeshLine(path, lines.lineNumber(), "negative vertex colour");
                    if (x[i] > maxColor) {
                        maxColor = float(x[i]);
                        maxColorLine = lines.lineNumber();
                    }
                }
                rawColors.emplace_back(float(x[3]), float(x[4]), float(x[5]), 1.0f);
                anyColor = true;
            } else {
                rawColors.emplace_back(0.0f);
            }
        } else if (key == "vt") {
            const size_t n = tokens.size() - 1;
            if (n < 1 || n > 3) failMeshLine(path, lines.lineNumber(), "'vt' needs 1 to 3 numbers");
            double uv[2] = {0, 0};
            for (size_t i = 0; i < std::min<size_t>(n, 2); ++i)
                if (!parseNumber(tokens[i + 1], uv[i]) || !std::isfinite(uv[i]))
                    failMeshLine(path, lines.lineNumber(),
                                 "'" + std::string(tokens[i + 1]) + "' is not a finite number");
            texcoords.emplace_back(float(uv[0]), float(uv[1]));
        } else if (key == "f" || key == "fo") {
            if (tokens.size() < 4)
                failMeshLine(path, lines.lineNumber(), "a face needs at least 3 vertices");
            corners.clear();
            cornerTex.clear();
            for (size_t i = 1; i < tokens.size(); ++i) {
                const std::string_view corner = tokens[i];
                const size_t slash = corner.find('/');
                corners.push_back(resolve(corner.substr(0, slash), part.positions.size(),
                                          maxVertexRef, maxVertexRefLine, "vertex"));
                std::string_view tex;
                if (slash != std::string_view::npos) {
                    tex = corner.substr(slash + 1);
                    tex = tex.substr(0, tex.find('/'));
                }
                if (!tex.empty())
                    cornerTex.push_back(resolve(tex, texcoords.size(), maxTexcoordRef,
                                                maxTexcoordRefLine, "texture coordinate"));
            }
            if (!cornerTex.empty() && cornerTex.size() != corners.size())
                failMeshLine(path, lines.lineNumber(),
                             "some corners of the face have texture coordinates, some do not");
            for (size_t k = 1; k + 1 < corners.size(); ++k) {
                part.triangles.emplace_back(corners[0], corners[k], corners[k + 1]);
                triTexcoords.push_back(
                    cornerTex.empty() ? glm::uvec3(kNone)
                                      : glm::uvec3(cornerTex[0], cornerTex[k], cornerTex[k + 1]));
                triMaterial.push_back(currentMaterial);
            }
        } else if (key == "mtllib") {
            sawMtllib = true;
            const std::string rest(trim(line.substr(key.size())));
            // One name with spaces, or several names separated by spaces: the whole rest if
            // that file exists, else the words if they all do; else the rest is what is missing.
            std::vector<std::string> names = {rest};
            if (tokens.size() > 2 && !findReferencedFile(baseDir, rest)) {
                std::vector<std::string> words(tokens.begin() + 1, tokens.end());
                if (std::all_of(words.begin(), words.end(), [&](const std::string& w) {
                        return findReferencedFile(baseDir, w).has_value();
                    }))
                    names = words;
            }
            for (const auto& name : names) {
                fs::path tried;
                const auto found = findReferencedFile(baseDir, name, &tried);
                if (!found) {
                    const std::string what = "material library '" + name +
                                             "' not found (looked for '" + tried.string() + "')";
                    if (!options.missingTextureColor) failMeshLine(path, lines.lineNumber(), what);
                    logWarning("read mesh: " + path + ": line " +
                               std::to_string(lines.lineNumber()) + ": " + what +
                               "; its materials get the missing-texture colour");
                    libraryMissing = true;
                    continue;
                }
                parseMtl(path, *found, name, library);
            }
        } else if (key == "usemtl") {
            sawUsemtl = true;
            const std::string name(trim(line.substr(key.size())));
            const auto it = partMaterialOf.find(name);
            if (it != partMaterialOf.end()) {
                currentMaterial = it->second;
            } else {
                Material m;
                m.name = name;
                const MtlMaterial* def = nullptr;
                size_t defIndex = 0;
                for (; defIndex < library.size(); ++defIndex) // the first definition wins
                    if (library[defIndex].name == name) {
                        def = &library[defIndex];
                        break;
                    }
                if (def) {
                    m.baseColor = glm::vec4(def->kd, def->d);
                } else if (libraryMissing) {
                    m.baseColor = *options.missingTextureColor;
                } else {
                    logWarning("read mesh: " + path + ": line " +
                               std::to_string(lines.lineNumber()) + ": material '" + name +
                               "' is not defined in any material library; using white");
                }
                part.materials.push_back(m);
                currentMaterial = int(part.materials.size() - 1);
                partMaterialOf[name] = currentMaterial;
                if (def) mtlOfPartMaterial[currentMaterial] = defIndex;
            }
        } else if (key == "vn" || key == "vp" || key == "g" || key == "o" || key == "s" ||
                   key == "l" || key == "p" || key == "usemap" || key == "maplib" || key == "lod" ||
                   key == "mg" || key == "bevel" || key == "c_interp" || key == "d_interp" ||
                   key == "shadow_obj" || key == "trace_obj" || key == "cstype" || key == "deg" ||
                   key == "bmat" || key == "step" || key == "curv" || key == "curv2" ||
                   key == "surf" || key == "parm" || key == "trim" || key == "hole" ||
                   key == "scrv" || key == "sp" || key == "end" || key == "con" || key == "call" ||
                   key == "csh" || key == "ctech" || key == "stech" || key == "vc") {
            // Not needed for printing (normals are recomputed from the geometry).
        } else {
            ++unknownStatements;
        }
    }

    if (part.triangles.empty()) {
        failMesh(path,
                 "no faces" +
                     (unknownStatements
                          ? " (and " + std::to_string(unknownStatements) +
                                " lines that are not OBJ statements: is it an OBJ file?)"
                          : std::string(" (a point cloud or an empty mesh cannot be printed)")));
    }
    if (maxVertexRef > part.positions.size())
        failMeshLine(path, maxVertexRefLine,
                     "face refers to vertex " + std::to_string(maxVertexRef) +
                         ", but the file has " + std::to_string(part.positions.size()) +
                         " vertices");
    if (maxTexcoordRef > texcoords.size())
        failMeshLine(path, maxTexcoordRefLine,
                     "face refers to texture coordinate " + std::to_string(maxTexcoordRef) +
                         ", but the file has " + std::to_string(texcoords.size()));

    if (anyColor) {
        float divisor = 1.0f;
        if (maxColor > 1.0f) {
            if (maxColor > 255.0f)
                failMeshLine(path, maxColorLine,
                             "vertex colour component " + std::to_string(maxColor) +
                                 " is neither in 0..1 nor in 0..255");
            divisor = 255.0f;
        }
        part.vertexColors.resize(part.positions.size());
        for (size_t i = 0; i < rawColors.size(); ++i)
            part.vertexColors[i] = rawColors[i].w > 0
                                       ? glm::vec4(glm::vec3(rawColors[i]) / divisor, 1.0f)
                                       : glm::vec4(1.0f);
    }

    const size_t nt = part.triangles.size();
    bool anyTexcoords = false;
    for (const auto& t : triTexcoords)
        anyTexcoords |= t.x != kNone;
    if (anyTexcoords) {
        part.cornerTexcoords.assign(3 * nt, glm::vec2(0.0f));
        for (size_t f = 0; f < nt; ++f)
            if (triTexcoords[f].x != kNone)
                for (int k = 0; k < 3; ++k)
                    part.cornerTexcoords[3 * f + k] = texcoords[triTexcoords[f][k]];
    }

    if (!sawMtllib && !sawUsemtl && anyTexcoords) {
        if (const auto png = findConventionalTexture(objPath)) {
            Material m;
            m.name = png->filename().string();
            part.materials.push_back(m);
            attachTexture(part, 0, png->filename().string(), baseDir,
                          "no mtllib; the PNG of the same base name beside the OBJ",
                          TextureWrap::Repeat, options);
            for (auto& mat : triMaterial)
                mat = 0;
        }
    }

    // Textures only for materials that a face with texture coordinates uses: a texture that
    // is never sampled cannot be missing.
    std::vector<bool> sampled(part.materials.size(), false);
    for (size_t f = 0; f < nt; ++f)
        if (triMaterial[f] >= 0 && triTexcoords[f].x != kNone)
            sampled[size_t(triMaterial[f])] = true;
    for (const auto& [index, libraryIndex] : mtlOfPartMaterial) {
        const MtlMaterial& def = library[libraryIndex];
        if (!def.mapKd.empty() && sampled[size_t(index)])
            attachTexture(part, index, def.mapKd, def.baseDir, def.mapKdWhere, def.wrap, options);
    }

    // A face without texture coordinates cannot sample its material's texture: give it the
    // material's colour alone (a copy without the texture), rather than texel (0, 0).
    std::map<int, int> untexturedCopy;
    for (size_t f = 0; f < nt; ++f) {
        const int m = triMaterial[f];
        if (m < 0 || triTexcoords[f].x != kNone || part.materials[size_t(m)].texture < 0) continue;
        auto it = untexturedCopy.find(m);
        if (it == untexturedCopy.end()) {
            Material copy = part.materials[size_t(m)];
            copy.name += " (faces without texture coordinates)";
            copy.texture = -1;
            part.materials.push_back(copy);
            it = untexturedCopy.emplace(m, int(part.materials.size() - 1)).first;
        }
        triMaterial[f] = it->second;
    }

    if (!part.materials.empty()) part.faceMaterial = std::move(triMaterial);
    return part;
}

} // namespace detail
} // namespace metamer
