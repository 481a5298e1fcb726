// Reader "3mf": 3D Manufacturing Format packages (core 1.x with the Materials and Properties
// extension; the legacy 0.93 colour markup), each build item one MeshPart.
//
// Why not lib3mf
// --------------
// Debian 12 has lib3mf 1.8.1 (2018; upstream is at 2.x). Probed on the 3MF Consortium's and
// lib3mf's own conformance files it accepted XML that is not well-formed (an attribute given
// twice, GEN-M-ADA-ITEM-TRANSFORM-0), duplicated resource ids, a <color> without its value and
// property indices out of range (a warning only), refused a valid file (multiprop-metallic.3mf:
// "Could not get XML Namespace"), and has no multiproperties. So the package is read here:
// libzip for the container (ZipPackage.h: size and ratio limits against zip bombs), expat for
// the XML (SafeXml.h: no DOCTYPE, so no XXE and no entity expansion).
//
// What a file becomes
// -------------------
// * The root relationship (_rels/.rels, type .../3dmodel) names the model part. Objects are
//   meshes or components (other objects with a transform; production-extension p:path may name
//   another model part of the package). Build items place objects with their transform; a
//   mirroring transform reverses the triangles so they stay counter-clockwise outward.
//   Objects of type "support" and "other" are not printed parts and are skipped.
// * Parts: with MeshReadOptions::splitParts each build item is one MeshPart (its components
//   flattened), named after the object's name (else "object ID"); repeated names get " #2", …
//   Without splitParts the whole build is one part named after the file.
// * Units: the model's unit (micron, millimeter, centimeter, inch, foot, meter; default mm) is
//   applied here: positions are in millimetres.
// * requiredextensions naming an extension other than Materials and Production is refused.
//
// Colour (Mesh.h multiplies sRGB; A is translucency)
// -----------------------------------------------
// Every triangle corner resolves to a property: the triangle's pid with p1/p2/p3 (p2 and p3
// default to p1), else the object's pid/pindex; none means white, A = 1.
// * basematerials: displaycolor (#RRGGBB or #RRGGBBAA, sRGB) is the colour; colorgroup: its
//   color; compositematerials: the displaycolors mixed by the values (normalised to sum 1).
//   These become vertex colours (a vertex is split where its corners disagree), so per-vertex
//   colours interpolate and per-face colours stay constant over the face.
// * texture2dgroup: a Material with the texture2d and the tex2coords as corner texcoords;
//   v = 0 is the image's bottom row. tilestyle wrap/mirror/clamp → Repeat/MirroredRepeat/
//   ClampToEdge ("none", which leaves the outside uncoloured, is read as clamp).
// * multiproperties: colour layers blend as the Materials extension says (§5: "mix", the
//   default, or "multiply", in linear RGB, alpha accumulated). A texture layer's texels are not
//   known to the reader, so the texture multiplies the colour accumulated before it (exact for
//   "multiply", and for "mix" where the texture is opaque); a texture "mix"ed over an opaque
//   colour prints opaque (AlphaMode::Opaque), as the mix would. Only the first texture layer is
//   printed (Mesh.h has one texture per material); both approximations are warned about.
// * Alpha is translucency, as for the other formats: a displaycolor's or colour's AA, a
//   texture's alpha channel. (The Materials extension calls colorgroup colours opaque outside
//   multiproperties; Metamer reads the alpha the file gives, like glTF BLEND.)
// * Legacy 0.93 (namespace .../2013/01): <color value="#RRGGBB"> and <material colorid> give
//   colours; value="tex(N)" with <texturevertices> and cv1..cv3 give textures.
// * Texture images are written once to a temporary folder (ZipPackage.h) for TextureSampler.
//   A texture missing from the package is an InputError unless missingTextureColor is set.
//
// Broken files are InputErrors naming the file, and the model part and line where it applies:
// a truncated or damaged zip, a zip bomb, malformed XML, a DOCTYPE, an encoding other than
// UTF-8/16, no model part, duplicated resource ids, a missing attribute, numbers that are not
// numbers (comma decimals), indices out of range, a build item or component naming no object,
// a component cycle, NaN coordinates or transforms, a pindex without a pid.
#include "SafeXml.h"
#include "ZipPackage.h"

#include "../common/EmbeddedFiles.h"

#include "../openmesh/ReaderSupport.h"

#include <metamer/core/Log.h>
#include <metamer/io/MeshReader.h>
#include <metamer/io/TextureSampler.h>

#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <tuple>
#include <variant>

namespace metamer {
namespace {

namespace fs = std::filesystem;
using threemf::XmlElement;

const char* const kCoreNs = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02";
const char* const kLegacyNs = "http://schemas.microsoft.com/3dmanufacturing/2013/01";
const char* const kMaterialNs = "http://schemas.microsoft.com/3dmanufacturing/material/2015/02";
const char* const kProductionNs = "http://schemas.microsoft.com/3dmanufacturing/production/2015/06";
const char* const kRelsNs = "http://schemas.openxmlformats.org/package/2006/relationships";
const char* const kModelRelType = "http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel";

// ---------------------------------------------------------------------------------------------
// The model as read

struct Texture2D {
    std::string path, contentType;
    TextureWrap wrapS = TextureWrap::Repeat, wrapT = TextureWrap::Repeat;
};
struct ColorList {
    std::vector<glm::vec4> colors; ///< basematerials displaycolor or colorgroup color
};
struct TexGroup {
    uint32_t texid = 0;
    std::vector<glm::vec2> uv;
};
struct Composite {
    uint32_t matid = 0;
    std::vector<uint32_t> matindices;
    std::vector<std::vector<double>> values;
};
struct Multi {
    std::vector<uint32_t> pids;
    std::vector<bool> mix; ///< per layer: blended by "mix" (the default), else "multiply"
    std::vector<std::vector<uint32_t>> pindices;
};
/// Legacy 0.93 <color>: a colour, or a texture (tex(N)).
struct LegacyColor {
    glm::vec4 color{1.0f};
    int texture = -1;
};
/// Legacy 0.93 <material colorid>.
struct LegacyMaterial {
    uint32_t colorid = 0;
};

struct Triangle {
    uint32_t v[3];
    std::optional<uint32_t> pid;
    std::optional<uint32_t> p[3];
    std::optional<uint32_t> cv[3]; ///< legacy texture vertices
};

struct Component {
    uint32_t objectid = 0;
    glm::dmat4 transform{1.0};
    std::string path; ///< another model part (production extension), or empty
};

struct Object {
    std::string name, type = "model";
    std::optional<uint32_t> pid, pindex;
    bool isMesh = false, isComponents = false;
    std::vector<glm::dvec3> vertices;
    std::vector<Triangle> triangles;
    std::vector<glm::vec2> legacyUv;
    std::vector<Component> components;
};

using Resource = std::variant<Texture2D, ColorList, TexGroup, Composite, Multi, LegacyColor,
                              LegacyMaterial, Object>;

struct BuildItem {
    uint32_t objectid = 0;
    glm::dmat4 transform{1.0};
};

struct Model {
    std::string partName; ///< "/3D/3dmodel.model"
    double unitMm = 1.0;
    bool legacy = false;
    std::map<uint32_t, Resource> resources;
    std::vector<uint32_t> legacyTextureIds; ///< legacy <texture> ids, for tex(N)
    std::set<uint32_t> baseMaterialIds;     ///< which ColorLists are basematerials
    std::vector<BuildItem> build;
    bool sawResources = false, sawBuild = false;
};

// ---------------------------------------------------------------------------------------------
// Attribute parsing

[[noreturn]] void fail(const std::string& what) {
    throw InputError(what);
}

std::string_view required(const XmlElement& e, const char* key) {
    const std::string_view* v = e.attribute(key);
    if (!v) fail("<" + std::string(e.local) + "> has no " + key + " attribute, which it must have");
    return *v;
}

double number(std::string_view text, const std::string& what) {
    double v;
    if (!detail::parseNumber(detail::trim(text), v))
        fail(what + " '" + std::string(text) + "' is not a number");
    if (!std::isfinite(v)) fail(what + " is " + std::string(text) + " (NaN or infinite)");
    return v;
}

uint32_t index(std::string_view text, const std::string& what) {
    int64_t v;
    if (!detail::parseInteger(detail::trim(text), v) || v < 0 || v > int64_t(UINT32_MAX))
        fail(what + " '" + std::string(text) + "' is not a non-negative integer");
    return uint32_t(v);
}

std::optional<uint32_t> optionalIndex(const XmlElement& e, const char* key) {
    const std::string_view* v = e.attribute(key);
    if (!v) return std::nullopt;
    return index(*v, std::string(key));
}

/// "#RRGGBB" or "#RRGGBBAA", sRGB.
glm::vec4 parseColor(std::string_view text) {
    const std::string t(detail::trim(text));
    auto hex = [](char c) -> int {
        if (c >= '0' && c <= '9') return c - '0';
        if (c >= 'a' && c <= 'f') return c - 'a' + 10;
        if (c >= 'A' && c <= 'F') return c - 'A' + 10;
        return -1;
    };
    if ((t.size() != 7 && t.size() != 9) || t[0] != '#')
        fail("colour '" + std::string(text) + "' is not #RRGGBB or #RRGGBBAA");
    float c[4] = {1.0f, 1.0f, 1.0f, 1.0f};
    for (size_t k = 0; k + 1 < t.size() / 2 + 1 && 1 + 2 * k + 1 < t.size(); ++k) {
        const int hi = hex(t[1 + 2 * k]), lo = hex(t[2 + 2 * k]);
        if (hi < 0 || lo < 0)
            fail("colour '" + std::string(text) + "' has a character that is not hex");
        c[k] = float(hi * 16 + lo) / 255.0f;
    }
    return glm::vec4(c[0], c[1], c[2], c[3]);
}

/// 3MF's 12-number row-vector affine matrix: p' = (x y z 1) · M.
glm::dmat4 parseTransform(std::string_view text) {
    std::vector<std::string_view> tokens;
    detail::splitTokens(text, tokens);
    if (tokens.size() != 12)
        fail("transform '" + std::string(text) + "' has " + std::to_string(tokens.size()) +
             " numbers, not 12");
    double m[12];
    for (size_t i = 0; i < 12; ++i)
        m[i] = number(std::string(tokens[i]), "transform number");
    glm::dmat4 out(1.0);            // glm is column-major: out[col][row]
    for (int r = 0; r < 4; ++r)     // input row r = m[3r..3r+2]
        for (int c = 0; c < 3; ++c) // x'_c = Σ_r p_r · m[3r + c]
            out[r][c] = m[3 * r + c];
    return out;
}

TextureWrap tileStyle(const std::string_view* text) {
    if (!text || *text == "wrap") return TextureWrap::Repeat;
    if (*text == "mirror") return TextureWrap::MirroredRepeat;
    if (*text == "clamp" || *text == "none") return TextureWrap::ClampToEdge;
    fail("tilestyle '" + std::string(*text) + "' is not wrap, mirror, clamp or none");
}

double unitToMm(std::string_view unit) {
    static const std::map<std::string, double> kUnits = {{"micron", 0.001},    {"millimeter", 1.0},
                                                         {"centimeter", 10.0}, {"inch", 25.4},
                                                         {"foot", 304.8},      {"meter", 1000.0}};
    const auto it = kUnits.find(std::string(unit));
    if (it == kUnits.end())
        fail("unit '" + std::string(unit) +
             "' is not one of micron, millimeter, centimeter, inch, foot, meter");
    return it->second;
}

// ---------------------------------------------------------------------------------------------
// The model part's XML → Model

class ModelParser {
public:
    explicit ModelParser(Model& model) : mModel(model) {}

    void namespaceDecl(std::string_view prefix, std::string_view uri) {
        mPrefixes[std::string(prefix)] = std::string(uri);
    }

    void start(const XmlElement& e) {
        const std::string_view ns = e.ns;
        const std::string_view name = e.local;
        // The fast path: nearly every element of a model is a vertex or a triangle.
        if (mObject && !mStack.empty() && (name == "vertex" || name == "triangle") &&
            (ns == kCoreNs || ns == kLegacyNs)) {
            const std::string& parent = mStack.back();
            if (name == "vertex" && parent == "vertices") {
                mObject->vertices.emplace_back(number(required(e, "x"), "vertex x"),
                                               number(required(e, "y"), "vertex y"),
                                               number(required(e, "z"), "vertex z"));
                mStack.emplace_back("vertex");
                return;
            }
            if (name == "triangle" && parent == "triangles") {
                mObject->triangles.push_back(triangle(e));
                mStack.emplace_back("triangle");
                return;
            }
        }
        const bool core = ns == kCoreNs || ns == kLegacyNs;
        const bool mat = ns == kMaterialNs;
        const std::string parent = mStack.empty() ? "" : mStack.back();
        mStack.push_back(core || mat ? std::string(name) : std::string());
        if (mStack.size() == 1) {
            if (!core || name != "model")
                fail("the root element is <" + std::string(name) + "> in namespace '" +
                     std::string(ns) + "', not a 3MF <model>");
            mModel.legacy = ns == kLegacyNs;
            if (const std::string_view* unit = e.attribute("unit")) mModel.unitMm = unitToMm(*unit);
            if (const std::string_view* req = e.attribute("requiredextensions"))
                checkRequired(*req);
            return;
        }
        if (!core && !mat) return; // other extensions' markup (mc:Ignorable and the like)
        // The elements inside a Materials resource are matched by name in either namespace:
        // the 3MF Consortium's own multiprop samples write <multi> without the m: prefix.
        if (core && name == "resources" && parent == "model") {
            mModel.sawResources = true;
        } else if (core && name == "build" && parent == "model") {
            mModel.sawBuild = true;
        } else if (core && name == "item" && parent == "build") {
            BuildItem item;
            item.objectid = index(required(e, "objectid"), "objectid");
            if (const std::string_view* t = e.attribute("transform"))
                item.transform = parseTransform(*t);
            mModel.build.push_back(item);
        } else if (parent == "resources") {
            startResource(e, name, core);
        } else if (core && name == "vertex" && parent == "vertices" && mObject) {
            mObject->vertices.emplace_back(number(required(e, "x"), "vertex x"),
                                           number(required(e, "y"), "vertex y"),
                                           number(required(e, "z"), "vertex z"));
        } else if (core && name == "triangle" && parent == "triangles" && mObject) {
            mObject->triangles.push_back(triangle(e));
        } else if (core && name == "texturevertex" && parent == "texturevertices" && mObject) {
            mObject->legacyUv.emplace_back(float(number(required(e, "u"), "texture vertex u")),
                                           float(number(required(e, "v"), "texture vertex v")));
        } else if (core && name == "mesh" && parent == "object" && mObject) {
            mObject->isMesh = true;
        } else if (core && name == "components" && parent == "object" && mObject) {
            mObject->isComponents = true;
        } else if (core && name == "component" && parent == "components" && mObject) {
            Component c;
            c.objectid = index(required(e, "objectid"), "component objectid");
            if (const std::string_view* t = e.attribute("transform"))
                c.transform = parseTransform(*t);
            if (const std::string_view* p = e.attribute("path", kProductionNs))
                c.path = std::string(*p);
            mObject->components.push_back(c);
        } else if (name == "color" && parent == "colorgroup") {
            current<ColorList>().colors.push_back(parseColor(required(e, "color")));
        } else if (core && name == "base" && parent == "basematerials") {
            current<ColorList>().colors.push_back(parseColor(required(e, "displaycolor")));
        } else if (name == "tex2coord" && parent == "texture2dgroup") {
            current<TexGroup>().uv.emplace_back(float(number(required(e, "u"), "tex2coord u")),
                                                float(number(required(e, "v"), "tex2coord v")));
        } else if (name == "composite" && parent == "compositematerials") {
            std::vector<std::string_view> tokens;
            const std::string_view text = required(e, "values");
            detail::splitTokens(text, tokens);
            std::vector<double> values;
            for (const auto& t : tokens)
                values.push_back(number(std::string(t), "composite value"));
            current<Composite>().values.push_back(values);
        } else if (name == "multi" && parent == "multiproperties") {
            std::vector<uint32_t> pindices;
            if (const std::string_view* text = e.attribute("pindices")) pindices = indexList(*text);
            current<Multi>().pindices.push_back(pindices);
        }
    }

    void end() {
        if (mStack.size() == 3 && mStack[1] == "resources") {
            mObject = nullptr;
            mCurrent = nullptr;
        }
        mStack.pop_back();
    }

private:
    void checkRequired(std::string_view text) {
        std::vector<std::string_view> tokens;
        detail::splitTokens(text, tokens);
        for (const auto& t : tokens) {
            const auto it = mPrefixes.find(std::string(t));
            if (it == mPrefixes.end())
                fail("requiredextensions names prefix '" + std::string(t) +
                     "', which no xmlns declares");
            if (it->second != kMaterialNs && it->second != kProductionNs)
                fail("the file requires the 3MF extension " + it->second +
                     ", which Metamer does not read (it reads Materials and Properties, and "
                     "Production's multi-part packages)");
        }
    }

    std::vector<uint32_t> indexList(std::string_view text) {
        std::vector<std::string_view> tokens;
        detail::splitTokens(text, tokens);
        std::vector<uint32_t> out;
        for (const auto& t : tokens)
            out.push_back(index(std::string(t), "index"));
        return out;
    }

    Triangle triangle(const XmlElement& e) {
        Triangle t;
        t.v[0] = index(required(e, "v1"), "triangle v1");
        t.v[1] = index(required(e, "v2"), "triangle v2");
        t.v[2] = index(required(e, "v3"), "triangle v3");
        if (mModel.legacy) {
            // 0.93: colorid or materialid is the property, cv1..cv3 texture vertices.
            t.pid = optionalIndex(e, "colorid");
            if (!t.pid) t.pid = optionalIndex(e, "materialid");
            t.cv[0] = optionalIndex(e, "cv1");
            t.cv[1] = optionalIndex(e, "cv2");
            t.cv[2] = optionalIndex(e, "cv3");
            return t;
        }
        t.pid = optionalIndex(e, "pid");
        t.p[0] = optionalIndex(e, "p1");
        t.p[1] = optionalIndex(e, "p2");
        t.p[2] = optionalIndex(e, "p3");
        return t;
    }

    template <class T> T& current() {
        T* r = mCurrent ? std::get_if<T>(mCurrent) : nullptr;
        if (!r) fail("an element sits in the wrong resource");
        return *r;
    }

    uint32_t newId(const XmlElement& e) {
        const uint32_t id = index(required(e, "id"), "resource id");
        if (mModel.resources.count(id))
            fail("resource id " + std::to_string(id) + " is used twice (ids must be unique)");
        return id;
    }

    void startResource(const XmlElement& e, std::string_view name, bool core) {
        if (core && name == "object") {
            const uint32_t id = newId(e);
            Object o;
            if (const std::string_view* n = e.attribute("name")) o.name = std::string(*n);
            if (const std::string_view* t = e.attribute("type")) o.type = std::string(*t);
            if (mModel.legacy) {
                o.pid = optionalIndex(e, "materialid");
                if (!o.pid) o.pid = optionalIndex(e, "colorid");
            } else {
                o.pid = optionalIndex(e, "pid");
                o.pindex = optionalIndex(e, "pindex");
                if (o.pindex && !o.pid)
                    fail("object " + std::to_string(id) + " has a pindex but no pid");
            }
            mCurrent = &(mModel.resources[id] = std::move(o));
            mObject = std::get_if<Object>(mCurrent);
        } else if (core && name == "basematerials") {
            const uint32_t id = newId(e);
            mModel.baseMaterialIds.insert(id);
            mCurrent = &(mModel.resources[id] = ColorList{});
        } else if (!core && name == "colorgroup") {
            mCurrent = &(mModel.resources[newId(e)] = ColorList{});
        } else if (!core && name == "texture2d") {
            const uint32_t id = newId(e);
            Texture2D t;
            t.path = std::string(required(e, "path"));
            t.contentType = std::string(required(e, "contenttype"));
            if (t.contentType != "image/png" && t.contentType != "image/jpeg")
                fail("texture2d " + std::to_string(id) + " has content type '" + t.contentType +
                     "'; 3MF allows image/png and image/jpeg");
            t.wrapS = tileStyle(e.attribute("tilestyleu"));
            t.wrapT = tileStyle(e.attribute("tilestylev"));
            mModel.resources[id] = t;
        } else if (!core && name == "texture2dgroup") {
            const uint32_t id = newId(e);
            TexGroup g;
            g.texid = index(required(e, "texid"), "texid");
            mCurrent = &(mModel.resources[id] = g);
        } else if (!core && name == "compositematerials") {
            const uint32_t id = newId(e);
            Composite c;
            c.matid = index(required(e, "matid"), "matid");
            c.matindices = indexList(required(e, "matindices"));
            mCurrent = &(mModel.resources[id] = c);
        } else if (!core && name == "multiproperties") {
            const uint32_t id = newId(e);
            Multi m;
            m.pids = indexList(required(e, "pids"));
            if (m.pids.empty()) fail("multiproperties " + std::to_string(id) + " has no pids");
            m.mix.assign(m.pids.size(), true);
            if (const std::string_view* b = e.attribute("blendmethods")) {
                std::vector<std::string_view> tokens;
                detail::splitTokens(*b, tokens);
                if (tokens.size() > m.pids.size() - 1)
                    fail("multiproperties " + std::to_string(id) + " has " +
                         std::to_string(tokens.size()) + " blendmethods for " +
                         std::to_string(m.pids.size()) + " pids (at most one fewer)");
                for (size_t k = 0; k < tokens.size(); ++k) {
                    if (tokens[k] != "mix" && tokens[k] != "multiply")
                        fail("blendmethod '" + std::string(tokens[k]) + "' is not mix or multiply");
                    m.mix[k + 1] = tokens[k] == "mix";
                }
            }
            mCurrent = &(mModel.resources[id] = m);
        } else if (core && mModel.legacy && name == "color") {
            const uint32_t id = newId(e);
            LegacyColor c;
            const std::string value(required(e, "value"));
            if (value.rfind("tex(", 0) == 0 && value.back() == ')') {
                const uint32_t n = index(value.substr(4, value.size() - 5), "tex()");
                if (n >= mModel.legacyTextureIds.size())
                    fail("colour " + std::to_string(id) + " names texture " + std::to_string(n) +
                         ", but " + std::to_string(mModel.legacyTextureIds.size()) +
                         " are declared before it");
                c.texture = int(mModel.legacyTextureIds[n]);
            } else {
                c.color = parseColor(value);
            }
            mModel.resources[id] = c;
        } else if (core && mModel.legacy && name == "material") {
            const uint32_t id = newId(e);
            mModel.resources[id] = LegacyMaterial{index(required(e, "colorid"), "colorid")};
        } else if (core && mModel.legacy && name == "texture") {
            const uint32_t id = newId(e);
            Texture2D t;
            t.path = std::string(required(e, "path"));
            if (const std::string_view* c = e.attribute("contenttype"))
                t.contentType = std::string(*c);
            mModel.resources[id] = t;
            mModel.legacyTextureIds.push_back(id);
        }
    }

    Model& mModel;
    std::vector<std::string> mStack;
    std::map<std::string, std::string> mPrefixes;
    Resource* mCurrent = nullptr;
    Object* mObject = nullptr;
};

// ---------------------------------------------------------------------------------------------
// The package

/// Target of the relationship of the given type in a .rels part, resolved against baseDir.
std::vector<std::string> relationshipTargets(const std::string& xml, const std::string& where,
                                             const std::string& type, const std::string& base) {
    std::vector<std::string> out;
    threemf::XmlHandler h;
    h.start = [&](const XmlElement& e) {
        if (e.local != "Relationship") return;
        const std::string_view* t = e.attribute("Type");
        const std::string_view* target = e.attribute("Target");
        if (!t || !target || *t != type) return;
        std::string path(*target);
        if (path.empty() || path[0] != '/') path = base + path;
        out.push_back(fs::path(path).lexically_normal().generic_string());
    };
    threemf::parseXml(xml, where, h);
    return out;
}

class Package {
public:
    Package(const std::string& path) : mPath(path), mZip(path) {}

    const Model& root() {
        if (!mRootName.empty()) return model(mRootName);
        const std::string rels = mZip.find("/_rels/.rels");
        if (rels.empty())
            fail(mPath, "the package has no _rels/.rels, so no model part can be found "
                        "(it is not a 3MF file, or it is damaged)");
        const std::vector<std::string> targets = relationshipTargets(
            mZip.read(rels), "read mesh: " + mPath + ": _rels/.rels", kModelRelType, "/");
        if (targets.empty())
            fail(mPath, "_rels/.rels has no relationship of type 3dmodel (not a 3MF file)");
        if (mZip.find(targets[0]).empty())
            fail(mPath, "_rels/.rels names the model part " + targets[0] +
                            ", which is not in the archive");
        mRootName = targets[0];
        return model(mRootName);
    }

    const Model& model(const std::string& partName) {
        const auto it = mModels.find(partName);
        if (it != mModels.end()) return *it->second;
        const std::string entry = mZip.find(partName);
        if (entry.empty()) fail(mPath, "the model part " + partName + " is not in the archive");
        auto model = std::make_unique<Model>();
        model->partName = partName;
        ModelParser parser(*model);
        threemf::XmlHandler h;
        h.start = [&](const XmlElement& e) { parser.start(e); };
        h.end = [&]() { parser.end(); };
        h.namespaceDecl = [&](std::string_view p, std::string_view u) {
            parser.namespaceDecl(p, u);
        };
        threemf::parseXml(mZip.read(entry), "read mesh: " + mPath + ": " + partName, h);
        if (!model->sawResources)
            fail(mPath, partName + " has no <resources> element, which 3MF requires");
        if (partName == mRootName && !model->sawBuild)
            fail(mPath, partName + " has no <build> element, which 3MF requires");
        return *(mModels[partName] = std::move(model));
    }

    /// A texture's image as a file TextureSampler can open; nothing if it is missing.
    std::optional<std::string> textureFile(const Texture2D& t, std::string* problem) {
        const auto it = mTextureFiles.find(t.path);
        if (it != mTextureFiles.end()) return it->second;
        const std::string entry = mZip.find(t.path);
        if (entry.empty()) {
            *problem = "texture " + t.path + " is not in the archive";
            return std::nullopt;
        }
        const std::string file =
            embedded::storeImage(mZip.read(entry), t.contentType, "read mesh: " + mPath + ": ");
        try {
            TextureSampler probe(/*cacheMegabytes=*/4);
            TextureRef ref;
            ref.path = file;
            probe.open(ref, "read mesh: " + mPath + ": texture " + t.path);
        } catch (const InputError& e) {
            *problem = e.what();
            return std::nullopt;
        }
        return mTextureFiles[t.path] = file;
    }

    const std::string& path() const { return mPath; }

private:
    [[noreturn]] static void fail(const std::string& path, const std::string& what) {
        detail::failMesh(path, what);
    }

    std::string mPath;
    threemf::ZipPackage mZip;
    std::string mRootName;
    std::map<std::string, std::unique_ptr<Model>> mModels;
    std::map<std::string, std::string> mTextureFiles;
};

// ---------------------------------------------------------------------------------------------
// Properties → colours and textures

struct CornerProperty {
    glm::vec4 color{1.0f};
    /// The texture was "mix"ed over an opaque colour: the result is opaque whatever its alpha.
    bool opaqueTexture = false;
    /// (model part, texture2d id) or none.
    const Texture2D* texture = nullptr;
    glm::vec2 uv{0.0f};
};

class PropertyResolver {
public:
    PropertyResolver(const Model& model, const std::string& where) : mModel(model), mWhere(where) {}

    CornerProperty resolve(uint32_t pid, uint32_t idx, const Object& obj,
                           std::optional<uint32_t> cv, int depth = 0) const {
        const auto it = mModel.resources.find(pid);
        if (it == mModel.resources.end())
            fail("property id " + std::to_string(pid) + " names no resource");
        CornerProperty out;
        const Resource& r = it->second;
        if (const auto* c = std::get_if<ColorList>(&r)) {
            out.color = at(c->colors, idx, pid, "colour");
        } else if (const auto* g = std::get_if<TexGroup>(&r)) {
            out.uv = at(g->uv, idx, pid, "tex2coord");
            out.texture = texture(g->texid, pid);
        } else if (const auto* m = std::get_if<Composite>(&r)) {
            const auto& values = at(m->values, idx, pid, "composite");
            const auto base = mModel.resources.find(m->matid);
            const ColorList* bm =
                base == mModel.resources.end() ? nullptr : std::get_if<ColorList>(&base->second);
            if (!bm)
                fail("compositematerials " + std::to_string(pid) + " names matid " +
                     std::to_string(m->matid) + ", which is not basematerials");
            // Missing values are 0, extra ones ignored; all zero means equal parts (§4.1).
            const size_t n = m->matindices.size();
            double total = 0.0;
            for (size_t k = 0; k < n && k < values.size(); ++k) {
                if (values[k] < 0) fail("a composite value is negative");
                total += values[k];
            }
            glm::dvec4 sum(0.0);
            for (size_t k = 0; k < n; ++k) {
                const double w =
                    total > 0 ? (k < values.size() ? values[k] : 0.0) / total : 1.0 / double(n);
                sum += w * glm::dvec4(at(bm->colors, m->matindices[k], m->matid, "base"));
            }
            out.color = n > 0 ? glm::vec4(sum) : glm::vec4(1.0f);
        } else if (const auto* m = std::get_if<Multi>(&r)) {
            if (depth > 0) fail("multiproperties " + std::to_string(pid) + " nests another");
            // Missing pindices are 0, extra ones are ignored (Materials extension §5.1).
            const auto& pindices = at(m->pindices, idx, pid, "multi");
            glm::dvec4 acc(1.0); // accumulated colour, linear RGB (§5: blending is linear)
            for (size_t l = 0; l < m->pids.size(); ++l) {
                const uint32_t layerIndex = l < pindices.size() ? pindices[l] : 0;
                const CornerProperty layer = resolve(m->pids[l], layerIndex, obj, cv, depth + 1);
                if (layer.texture) {
                    // Texels are not known here: the texture multiplies the accumulated colour
                    // (exact for "multiply"; for "mix" exact where the texture is opaque, and
                    // a mix over an opaque colour stays opaque).
                    if (out.texture) {
                        warnOnce(mWarnedSecondTexture,
                                 "multiproperties " + std::to_string(pid) +
                                     " layers several textures; only the first is printed");
                        continue;
                    }
                    out.texture = layer.texture;
                    out.uv = layer.uv;
                    if (l > 0 && m->mix[l]) {
                        out.opaqueTexture = acc.a >= 1.0;
                        warnOnce(mWarnedMix, "multiproperties " + std::to_string(pid) +
                                                 " mixes a texture over a colour; it is printed "
                                                 "as their product");
                    }
                    continue;
                }
                const glm::dvec4 n(toLinear(layer.color.r), toLinear(layer.color.g),
                                   toLinear(layer.color.b), layer.color.a);
                if (l == 0)
                    acc = n;
                else if (m->mix[l])
                    acc = glm::dvec4(glm::dvec3(n) * n.a + glm::dvec3(acc) * (1.0 - n.a),
                                     n.a + acc.a * (1.0 - n.a));
                else
                    acc *= n;
            }
            out.color = glm::vec4(toSrgb(acc.r), toSrgb(acc.g), toSrgb(acc.b),
                                  float(std::clamp(acc.a, 0.0, 1.0)));
        } else if (const auto* lm = std::get_if<LegacyMaterial>(&r)) {
            if (depth > 2) fail("legacy material " + std::to_string(pid) + " loops");
            return resolve(lm->colorid, 0, obj, cv, depth + 1);
        } else if (const auto* lc = std::get_if<LegacyColor>(&r)) {
            out.color = lc->color;
            if (lc->texture >= 0) {
                out.texture = texture(uint32_t(lc->texture), pid);
                if (cv) out.uv = at(obj.legacyUv, *cv, pid, "texture vertex");
            }
        } else {
            fail("property id " + std::to_string(pid) + " names a resource that is no property");
        }
        return out;
    }

    /// Checks a multiproperties group against the Materials extension's rules.
    void checkMulti(uint32_t id, const Multi& m) const {
        int colorgroups = 0, bases = 0;
        for (size_t l = 0; l < m.pids.size(); ++l) {
            const auto it = mModel.resources.find(m.pids[l]);
            if (it == mModel.resources.end())
                fail("multiproperties " + std::to_string(id) + " names pid " +
                     std::to_string(m.pids[l]) + ", which does not exist");
            const Resource& r = it->second;
            if (std::get_if<Multi>(&r))
                fail("multiproperties " + std::to_string(id) + " names another multiproperties");
            const ColorList* c = std::get_if<ColorList>(&r);
            if (c && isBaseMaterials(m.pids[l])) {
                if (l != 0)
                    fail("multiproperties " + std::to_string(id) +
                         " has basematerials in a layer other than the first");
                ++bases;
            } else if (c) {
                ++colorgroups;
            } else if (std::get_if<Composite>(&r) && l != 0) {
                fail("multiproperties " + std::to_string(id) +
                     " has compositematerials in a layer other than the first");
            }
        }
        if (colorgroups > 1)
            fail("multiproperties " + std::to_string(id) +
                 " references more than one colorgroup (the Materials extension allows one)");
        (void)bases;
    }

    bool isBaseMaterials(uint32_t id) const { return mModel.baseMaterialIds.count(id) != 0; }
    bool isLegacy() const { return mModel.legacy; }

private:
    static double toLinear(float s) {
        return s <= 0.04045f ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4);
    }
    static float toSrgb(double l) {
        const double c = std::clamp(l, 0.0, 1.0);
        return float(c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1.0 / 2.4) - 0.055);
    }
    void warnOnce(bool& flag, const std::string& what) const {
        if (flag) return;
        flag = true;
        logWarning(mWhere + ": " + what);
    }

    template <class T>
    static const T& at(const std::vector<T>& v, uint32_t i, uint32_t pid, const char* what) {
        if (i >= v.size())
            fail("property index " + std::to_string(i) + " of resource " + std::to_string(pid) +
                 " is out of range (it has " + std::to_string(v.size()) + " " + what + " entries)");
        return v[i];
    }

    const Texture2D* texture(uint32_t id, uint32_t from) const {
        const auto it = mModel.resources.find(id);
        const Texture2D* t =
            it == mModel.resources.end() ? nullptr : std::get_if<Texture2D>(&it->second);
        if (!t)
            fail("resource " + std::to_string(from) + " names texture " + std::to_string(id) +
                 ", which is not a texture2d");
        return t;
    }

    const Model& mModel;
    std::string mWhere;
    mutable bool mWarnedMix = false, mWarnedSecondTexture = false;
};

// ---------------------------------------------------------------------------------------------
// Building parts

class PartBuilder {
public:
    PartBuilder(Package& package, const MeshReadOptions& options, std::string name)
        : mPackage(package), mOptions(options) {
        mPart.name = std::move(name);
        mPart.sourceFile = package.path();
    }

    /// Adds object `id` of `model` placed by `world` (in the model's units → mm applied by the
    /// caller through `world`).
    void addObject(const Model& model, uint32_t id, const glm::dmat4& world,
                   const PropertyResolver& props,
                   std::vector<std::pair<const Model*, uint32_t>>& path, const std::string& from) {
        const auto it = model.resources.find(id);
        const Object* obj =
            it == model.resources.end() ? nullptr : std::get_if<Object>(&it->second);
        if (!obj)
            fail(from + " names object " + std::to_string(id) + ", which " + model.partName +
                 " does not define");
        for (const auto& p : path)
            if (p.first == &model && p.second == id)
                fail("the components form a cycle through object " + std::to_string(id));
        if (path.size() > 64) fail("components nest deeper than 64 levels");
        if (obj->type == "support" || obj->type == "other") {
            logVerbose("read mesh: " + mPackage.path() + ": object " + std::to_string(id) +
                       " is of type '" + obj->type + "' and is not printed as a part");
            return;
        }
        // Components may share objects, so the instances can double at every level: bound them.
        if (++mInstances > kMaxInstances)
            fail("the components expand to more than " + std::to_string(kMaxInstances) +
                 " object instances");
        path.emplace_back(&model, id);
        if (obj->isMesh) addMesh(*obj, id, world, props);
        for (const Component& c : obj->components) {
            const Model& target = c.path.empty() ? model : mPackage.model(c.path);
            if (&target == &model)
                addObject(model, c.objectid, world * c.transform, props, path,
                          "object " + std::to_string(id) + "'s component");
            else
                addObject(target, c.objectid, world * c.transform, resolverFor(target), path,
                          "object " + std::to_string(id) + "'s component (" + c.path + ")");
        }
        path.pop_back();
    }

    MeshPart take() { return std::move(mPart); }
    bool empty() const { return mPart.triangles.empty(); }

    std::function<const PropertyResolver&(const Model&)> resolverFor;

private:
    struct VertexKey {
        uint32_t vertex;
        uint32_t bits[4];
        bool operator<(const VertexKey& o) const {
            if (vertex != o.vertex) return vertex < o.vertex;
            return std::lexicographical_compare(bits, bits + 4, o.bits, o.bits + 4);
        }
    };

    void addMesh(const Object& obj, uint32_t id, const glm::dmat4& world,
                 const PropertyResolver& props) {
        const std::string what = "object " + std::to_string(id);
        const size_t nv = obj.vertices.size();
        if (mPart.triangles.size() + obj.triangles.size() > kMaxTriangles)
            fail("the build expands to more than " + std::to_string(kMaxTriangles) +
                 " triangles in one part");
        const bool mirrored = glm::determinant(glm::dmat3(world)) < 0.0;
        // Corner properties first: they decide whether vertices split. A mesh without any
        // property (the common uncoloured case) keeps none, to stay as fast as it can.
        const bool anyProperty =
            obj.pid || std::any_of(obj.triangles.begin(), obj.triangles.end(),
                                   [](const Triangle& t) { return t.pid.has_value(); });
        std::vector<CornerProperty> corners(anyProperty ? 3 * obj.triangles.size() : 0);
        const CornerProperty kNone;
        bool anyColor = false, anyTexture = false;
        for (size_t f = 0; f < obj.triangles.size(); ++f) {
            const Triangle& t = obj.triangles[f];
            for (int k = 0; k < 3; ++k)
                if (t.v[k] >= nv)
                    fail(what + " triangle " + std::to_string(f) + " refers to vertex " +
                         std::to_string(t.v[k]) + ", but the mesh has " + std::to_string(nv) +
                         " vertices");
            const std::optional<uint32_t> pid = t.pid ? t.pid : obj.pid;
            if (!pid || !anyProperty) continue;
            uint32_t p[3];
            if (t.p[0]) {
                p[0] = *t.p[0];
                p[1] = t.p[1].value_or(p[0]);
                p[2] = t.p[2].value_or(p[0]);
            } else if (!t.pid || t.pid == obj.pid || props.isLegacy()) {
                p[0] = p[1] = p[2] = obj.pindex.value_or(0);
            } else {
                fail(what + " triangle " + std::to_string(f) + " has a pid but no p1");
            }
            for (int k = 0; k < 3; ++k) {
                CornerProperty& c = corners[3 * f + size_t(k)];
                c = props.resolve(*pid, p[k], obj, t.cv[k]);
                if (c.color != glm::vec4(1.0f)) anyColor = true;
                if (c.texture) anyTexture = true;
            }
        }

        const size_t base = mPart.positions.size();
        std::map<VertexKey, uint32_t> split;
        std::vector<uint32_t> plain(nv, UINT32_MAX);
        auto vertexFor = [&](uint32_t v, const glm::vec4& color) -> uint32_t {
            if (!anyColor && !mHasColors) {
                if (plain[v] == UINT32_MAX) {
                    plain[v] = uint32_t(mPart.positions.size());
                    mPart.positions.push_back(glm::dvec3(world * glm::dvec4(obj.vertices[v], 1.0)));
                }
                return plain[v];
            }
            VertexKey key{v, {}};
            std::memcpy(key.bits, &color[0], sizeof(key.bits));
            const auto found = split.find(key);
            if (found != split.end()) return found->second;
            const uint32_t n = uint32_t(mPart.positions.size());
            mPart.positions.push_back(glm::dvec3(world * glm::dvec4(obj.vertices[v], 1.0)));
            mPart.vertexColors.push_back(color);
            split.emplace(key, n);
            return n;
        };
        if (anyColor && !mHasColors) {
            mPart.vertexColors.assign(base, glm::vec4(1.0f));
            mHasColors = true;
        }
        if (anyTexture && !mHasUv) {
            mPart.cornerTexcoords.assign(3 * mPart.triangles.size(), glm::vec2(0.0f));
            mPart.faceMaterial.assign(mPart.triangles.size(), -1);
            mHasUv = true;
        }
        if (mPart.triangles.empty()) { // not later: exact reserves would defeat the doubling
            mPart.triangles.reserve(obj.triangles.size());
            mPart.positions.reserve(nv);
        }
        for (size_t f = 0; f < obj.triangles.size(); ++f) {
            const Triangle& t = obj.triangles[f];
            const CornerProperty* c = anyProperty ? &corners[3 * f] : nullptr;
            auto corner = [&](int k) -> const CornerProperty& { return c ? c[k] : kNone; };
            glm::uvec3 tri;
            for (int k = 0; k < 3; ++k)
                tri[k] = vertexFor(t.v[k], corner(k).color);
            glm::vec2 uv[3] = {corner(0).uv, corner(1).uv, corner(2).uv};
            if (mirrored) {
                std::swap(tri[1], tri[2]);
                std::swap(uv[1], uv[2]);
            }
            mPart.triangles.push_back(tri);
            if (mHasUv) {
                const Texture2D* tex = corner(0).texture;
                mPart.faceMaterial.push_back(tex ? materialFor(*tex, corner(0).opaqueTexture) : -1);
                mPart.cornerTexcoords.insert(mPart.cornerTexcoords.end(), uv, uv + 3);
            }
        }
    }

    int materialFor(const Texture2D& tex, bool opaque) {
        const auto it = mMaterials.find({&tex, opaque});
        if (it != mMaterials.end()) return it->second;
        Material m;
        m.name = tex.path;
        if (opaque) m.alphaMode = Material::AlphaMode::Opaque;
        std::string problem;
        const auto file = mPackage.textureFile(tex, &problem);
        if (file) {
            TextureRef ref;
            ref.path = *file;
            ref.wrapS = tex.wrapS;
            ref.wrapT = tex.wrapT;
            ref.flipV = false; // 3MF: v = 0 is the bottom of the image
            m.texture = int(mPart.textures.size());
            mPart.textures.push_back(ref);
        } else if (mOptions.missingTextureColor) {
            logWarning("read mesh: " + mPackage.path() + ": " + problem +
                       "; using the missing-texture colour instead");
            m.baseColor = *mOptions.missingTextureColor;
        } else {
            fail(problem);
        }
        const int slot = int(mPart.materials.size());
        mPart.materials.push_back(m);
        mMaterials.emplace(std::make_pair(&tex, opaque), slot);
        return slot;
    }

    static constexpr size_t kMaxInstances = 1000000;
    static constexpr size_t kMaxTriangles = 200000000;

    Package& mPackage;
    const MeshReadOptions& mOptions;
    size_t mInstances = 0;
    MeshPart mPart;
    bool mHasColors = false, mHasUv = false;
    std::map<std::pair<const Texture2D*, bool>, int> mMaterials;
};

// ---------------------------------------------------------------------------------------------

class ThreeMfReader final : public MeshReader {
public:
    std::vector<std::string> extensions() const override { return {"3mf"}; }

    std::vector<MeshPart> read(const std::string& path,
                               const MeshReadOptions& options) const override {
        try {
            return readPackage(path, options);
        } catch (const InputError& e) {
            const std::string message = e.what();
            if (message.rfind("read mesh: ", 0) == 0) throw;
            throw InputError("read mesh: " + path + ": " + message);
        }
    }

private:
    static std::vector<MeshPart> readPackage(const std::string& path,
                                             const MeshReadOptions& options) {
        Package package(path);
        const Model& root = package.root();

        std::map<const Model*, std::unique_ptr<PropertyResolver>> resolvers;
        auto resolverFor = [&](const Model& m) -> const PropertyResolver& {
            auto& slot = resolvers[&m];
            if (!slot) {
                slot = std::make_unique<PropertyResolver>(m, "read mesh: " + path);
                for (const auto& [id, r] : m.resources)
                    if (const auto* multi = std::get_if<Multi>(&r)) slot->checkMulti(id, *multi);
                for (const auto& [id, r] : m.resources)
                    if (const auto* g = std::get_if<TexGroup>(&r)) {
                        const auto t = m.resources.find(g->texid);
                        if (t == m.resources.end() || !std::get_if<Texture2D>(&t->second))
                            throw InputError("texture2dgroup " + std::to_string(id) +
                                             " names texid " + std::to_string(g->texid) +
                                             ", which is not a texture2d");
                    }
            }
            return *slot;
        };

        const glm::dmat4 toMm = glm::dmat4(glm::dmat3(root.unitMm));
        std::vector<MeshPart> parts;
        std::map<std::string, int> names;
        auto builderFor = [&](std::string name) {
            PartBuilder b(package, options, std::move(name));
            b.resolverFor = resolverFor;
            return b;
        };
        std::optional<PartBuilder> whole;
        if (!options.splitParts) whole.emplace(builderFor(fs::path(path).stem().string()));
        for (size_t i = 0; i < root.build.size(); ++i) {
            const BuildItem& item = root.build[i];
            const auto it = root.resources.find(item.objectid);
            const Object* obj =
                it == root.resources.end() ? nullptr : std::get_if<Object>(&it->second);
            if (!obj)
                throw InputError("build item " + std::to_string(i + 1) + " names object " +
                                 std::to_string(item.objectid) +
                                 ", which the model does not "
                                 "define");
            std::vector<std::pair<const Model*, uint32_t>> stack;
            const std::string from = "build item " + std::to_string(i + 1);
            if (whole) {
                whole->addObject(root, item.objectid, toMm * item.transform, resolverFor(root),
                                 stack, from);
                continue;
            }
            std::string name =
                obj->name.empty() ? "object " + std::to_string(item.objectid) : obj->name;
            if (const int n = ++names[name]; n > 1) name += " #" + std::to_string(n);
            PartBuilder b = builderFor(name);
            b.addObject(root, item.objectid, toMm * item.transform, resolverFor(root), stack, from);
            if (!b.empty()) parts.push_back(b.take());
        }
        if (whole && !whole->empty()) parts.push_back(whole->take());
        if (parts.empty())
            throw InputError("the build holds no triangles (" + std::to_string(root.build.size()) +
                             " build items)");
        return parts;
    }
};

const Registrar<MeshReaderRegistry> sRegister("3mf",
                                              [] { return std::make_unique<ThreeMfReader>(); });

} // namespace
} // namespace metamer
