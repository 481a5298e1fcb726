// Reader "vrml": VRML97 / VRML 2.0 (.wrl), also gzip-compressed (.wrl.gz, .wrz). The grammar is
// VrmlParser.cc (why not Coin3D: see there); this file turns the node tree into MeshParts.
//
// What a file becomes
// -------------------
// * Parts: each top-level node with a DEF name, and each top-level Shape, is one MeshPart named
//   by its DEF (else "Shape N"); unnamed grouping nodes (Transform, Group, Anchor, Billboard,
//   Collision, Switch, LOD) and Inlines at the top are looked into, so their children count as
//   top-level. Repeated names get " #2", … Without MeshReadOptions::splitParts the whole file is
//   one part named after the file.
// * Structure: Transform (translation, rotation, scale, scaleOrientation, center, in VRML's
//   order T·C·R·SR·S·SR⁻¹·C⁻¹), Group, Anchor, Billboard (as a group), Collision (its children;
//   the proxy is not printed), Switch (whichChoice), LOD (its first, most detailed level),
//   Inline (the first url that names a local file, relative to the including file; an Inline
//   that includes itself, directly or not, is refused), DEF/USE (a USE is instanced each time),
//   PROTO (instantiated; EXTERNPROTO instances are skipped). A mirroring transform reverses the
//   triangles so they stay counter-clockwise outward.
// * Geometry: IndexedFaceSet (coord, coordIndex; polygons triangulated: fans when convex, ear
//   clipping in the polygon's plane when convex FALSE; ccw FALSE reverses them; solid is
//   irrelevant to printing), and the primitives Box, Sphere, Cylinder, Cone with 128 segments
//   around and 64 from pole to pole (flat faces within 6·10⁻⁴ of the radius of the true
//   surface: 15 µm on a 50 mm sphere, less than one J750 voxel; the reader does not know the
//   voxel size, so this is fixed), and
//   ElevationGrid and Extrusion, each with VRML97's default texture mapping. Text,
//   IndexedLineSet and PointSet are skipped with a warning (they are not surfaces).
// * Units: VRML's unit is the metre, like glTF's; the scene layer multiplies by 1000 (use
//   --scale 0.001 for the many printing exports that write mm).
//
// Colour (VRML97 §4.14 lighting model, read as sRGB; A is translucency = 1 − transparency)
// -------------------------------------------------------------------------------------
// * No texture: a Color node's colours (per vertex or per face, colorIndex or coordIndex order)
//   replace Material.diffuseColor; A = 1 − Material.transparency. Without a Material the shape
//   is unlit white (or its Color), A = 1.
// * ImageTexture (PNG, JPEG, any image OpenImageIO reads) or PixelTexture: an RGB(A) texture
//   replaces the diffuse colour and the Color node; a 1- or 2-component (intensity) texture
//   multiplies diffuseColor. A texture with an alpha channel gives A (Material.transparency is
//   then ignored, as VRML97 says), otherwise A = 1 − transparency. repeatS/repeatT FALSE clamp.
//   TextureTransform is applied to the texture coordinates (Tc' = −C·S·R·C·T·Tc). v = 0 is the
//   bottom of the image. A PixelTexture is written as a PNG to a temporary folder.
// * A texture that is missing or unreadable is an InputError naming the file and the texture,
//   unless MeshReadOptions::missingTextureColor is set (then that RGBA multiplies the colour).
//
// Broken files are InputErrors naming the file (and line): a bad header, a syntax error, an
// unknown node type or field, a field with the wrong number of values, an index out of range,
// NaN or infinite numbers, a cyclic USE or Inline, nesting deeper than 256, a truncated or
// oversized gzip stream.
#include "VrmlParser.h"

#include "../common/EmbeddedFiles.h"
#include "../openmesh/ReaderSupport.h"

#include <metamer/core/Log.h>
#include <metamer/io/MeshReader.h>

#include <OpenImageIO/imageio.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>
#include <tuple>
#include <unordered_map>

namespace metamer {
namespace {

namespace fs = std::filesystem;
using vrml::Node;
using vrml::NodePtr;
using vrml::Value;

constexpr int kSegments = 128; ///< around a Sphere, Cylinder or Cone
constexpr double kPi = 3.14159265358979323846;

// ---------------------------------------------------------------------------------------------
// Files

/// The file, inflated when it starts with the gzip signature. Refuses more than 2 GiB, or a
/// stream that expands more than 1000 times past 64 MiB (a gzip bomb), and truncated streams.
std::string readVrmlFile(const std::string& path) {
    std::string raw = detail::readWholeFile(path);
    if (raw.size() < 2 || uint8_t(raw[0]) != 0x1f || uint8_t(raw[1]) != 0x8b) return raw;
    z_stream z{};
    if (inflateInit2(&z, 16 + MAX_WBITS) != Z_OK) detail::failMesh(path, "zlib failed to start");
    z.next_in = reinterpret_cast<Bytef*>(raw.data());
    z.avail_in = uInt(std::min<size_t>(raw.size(), UINT32_MAX));
    std::string out;
    const uint64_t kMax = uint64_t(2) << 30;
    int rc = Z_OK;
    while (rc != Z_STREAM_END) {
        if (out.size() >= kMax ||
            (out.size() > (uint64_t(64) << 20) && out.size() > 1000 * uint64_t(raw.size()))) {
            inflateEnd(&z);
            detail::failMesh(path, "the gzip stream expands to more than " +
                                       std::to_string(out.size()) + " bytes from " +
                                       std::to_string(raw.size()) + " (a gzip bomb?)");
        }
        const size_t at = out.size();
        out.resize(at + (size_t(1) << 20));
        z.next_out = reinterpret_cast<Bytef*>(out.data() + at);
        z.avail_out = uInt(1) << 20;
        rc = inflate(&z, Z_NO_FLUSH);
        out.resize(out.size() - z.avail_out);
        if (rc != Z_OK && rc != Z_STREAM_END) {
            inflateEnd(&z);
            detail::failMesh(path, rc == Z_BUF_ERROR
                                       ? "the gzip stream is truncated"
                                       : "the gzip stream is damaged (zlib: " +
                                             std::string(z.msg ? z.msg : "error") + ")");
        }
    }
    inflateEnd(&z);
    return out;
}

// ---------------------------------------------------------------------------------------------
// Typed access to fields

class Fields {
public:
    Fields(const Node& node, const std::string& where, std::initializer_list<const char*> known)
        : mNode(node), mWhere(where) {
        for (const auto& [name, value] : node.fields) {
            bool ok = false;
            for (const char* k : known)
                ok |= name == k;
            if (!ok) fail(value.line, mNode.type + " has no field '" + name + "'");
        }
    }

    [[noreturn]] void fail(size_t line, const std::string& what) const {
        throw InputError(mWhere + "line " + std::to_string(line) + ": " + what);
    }
    [[noreturn]] void fail(const std::string& what) const { fail(mNode.line, what); }

    const Value* get(const char* name) const { return mNode.field(name); }

    std::vector<double> numbers(const char* name, size_t count, std::vector<double> dflt) const {
        const Value* v = get(name);
        if (!v) return dflt;
        if (v->numbers.size() != count || !v->strings.empty() || !v->bools.empty() ||
            !v->nodes.empty())
            fail(v->line, mNode.type + "." + name + " needs " + std::to_string(count) +
                              " numbers, not " + describe(*v));
        return v->numbers;
    }
    double number(const char* name, double dflt) const { return numbers(name, 1, {dflt})[0]; }
    glm::dvec3 vec3(const char* name, glm::dvec3 dflt) const {
        const auto n = numbers(name, 3, {dflt.x, dflt.y, dflt.z});
        return {n[0], n[1], n[2]};
    }
    glm::dvec2 vec2(const char* name, glm::dvec2 dflt) const {
        const auto n = numbers(name, 2, {dflt.x, dflt.y});
        return {n[0], n[1]};
    }
    /// MF numbers in tuples of `arity`.
    const std::vector<double>& list(const char* name, size_t arity) const {
        static const std::vector<double> kEmpty;
        const Value* v = get(name);
        if (!v) return kEmpty;
        if (!v->strings.empty() || !v->bools.empty() || !v->nodes.empty() ||
            v->numbers.size() % arity != 0)
            fail(v->line, mNode.type + "." + name + " needs numbers in groups of " +
                              std::to_string(arity) + ", not " + describe(*v));
        return v->numbers;
    }
    std::vector<int64_t> indices(const char* name) const {
        const std::vector<double>& d = list(name, 1);
        std::vector<int64_t> out;
        out.reserve(d.size());
        for (const double x : d) {
            if (x != std::floor(x) || std::fabs(x) > 2147483647.0)
                fail(get(name)->line, mNode.type + "." + name + " holds " + std::to_string(x) +
                                          ", which is not an index");
            out.push_back(int64_t(x));
        }
        return out;
    }
    bool boolean(const char* name, bool dflt) const {
        const Value* v = get(name);
        if (!v) return dflt;
        if (v->bools.size() != 1 || !v->numbers.empty())
            fail(v->line, mNode.type + "." + name + " needs TRUE or FALSE");
        return v->bools[0];
    }
    std::vector<std::string> strings(const char* name) const {
        const Value* v = get(name);
        if (!v) return {};
        if (!v->numbers.empty() || !v->nodes.empty())
            fail(v->line, mNode.type + "." + name + " needs strings");
        return v->strings;
    }
    /// An SFNode field: the node or nullptr; `allowed` lists the types it may have.
    const Node* node(const char* name, std::initializer_list<const char*> allowed) const {
        const Value* v = get(name);
        if (!v || v->nodes.empty()) {
            if (v && (!v->numbers.empty() || !v->strings.empty() || !v->bools.empty()))
                fail(v->line, mNode.type + "." + name + " needs a node");
            return nullptr;
        }
        if (v->nodes.size() > 1) fail(v->line, mNode.type + "." + name + " holds several nodes");
        checkType(*v->nodes[0], name, allowed, v->line);
        return v->nodes[0].get();
    }
    std::vector<const Node*> nodes(const char* name) const {
        const Value* v = get(name);
        std::vector<const Node*> out;
        if (!v) return out;
        if (!v->numbers.empty() || !v->strings.empty() || !v->bools.empty())
            fail(v->line, mNode.type + "." + name + " needs nodes");
        for (const auto& n : v->nodes)
            out.push_back(n.get());
        return out;
    }

    void checkType(const Node& n, const char* name, std::initializer_list<const char*> allowed,
                   size_t line) const {
        if (allowed.size() == 0) return;
        for (const char* a : allowed)
            if (n.type == a) return;
        fail(line, mNode.type + "." + name + " cannot hold a " + n.type + " node");
    }

private:
    static std::string describe(const Value& v) {
        if (!v.nodes.empty()) return "a node";
        if (!v.strings.empty()) return "a string";
        if (!v.bools.empty()) return "TRUE/FALSE";
        return std::to_string(v.numbers.size()) + " numbers";
    }

    const Node& mNode;
    const std::string& mWhere;
};

/// Node types that may not stand where children go (top level, children, level, choice).
bool isChildNode(const std::string& type) {
    static const std::set<std::string> kNotChildren = {"Appearance",
                                                       "Material",
                                                       "ImageTexture",
                                                       "PixelTexture",
                                                       "MovieTexture",
                                                       "TextureTransform",
                                                       "Box",
                                                       "Cone",
                                                       "Cylinder",
                                                       "Sphere",
                                                       "IndexedFaceSet",
                                                       "IndexedLineSet",
                                                       "PointSet",
                                                       "ElevationGrid",
                                                       "Extrusion",
                                                       "Text",
                                                       "Coordinate",
                                                       "Color",
                                                       "Normal",
                                                       "TextureCoordinate",
                                                       "FontStyle"};
    return kNotChildren.count(type) == 0;
}

// ---------------------------------------------------------------------------------------------
// Appearance

struct Look {
    glm::vec4 base{1.0f};     ///< material factor (see the colour notes above)
    bool useColorNode = true; ///< false when an RGB(A) texture replaces the Color node
    std::optional<TextureRef> texture;
    glm::dmat3 texMatrix{1.0}; ///< TextureTransform, in homogeneous 2-D
    std::string name;

    bool operator<(const Look& o) const {
        auto key = [](const Look& l) {
            return std::make_tuple(
                l.base.x, l.base.y, l.base.z, l.base.w, l.texture ? l.texture->path : std::string(),
                l.texture ? int(l.texture->wrapS) : -1, l.texture ? int(l.texture->wrapT) : -1);
        };
        return key(*this) < key(o);
    }
};

glm::dmat3 translate2(glm::dvec2 t) {
    glm::dmat3 m(1.0);
    m[2] = glm::dvec3(t, 1.0);
    return m;
}

glm::dmat3 textureTransform(const Node& n, const std::string& where) {
    const Fields f(n, where, {"center", "rotation", "scale", "translation"});
    const glm::dvec2 c = f.vec2("center", {0, 0});
    const double r = f.number("rotation", 0.0);
    const glm::dvec2 s = f.vec2("scale", {1, 1});
    const glm::dvec2 t = f.vec2("translation", {0, 0});
    glm::dmat3 rot(1.0);
    rot[0] = glm::dvec3(std::cos(r), std::sin(r), 0);
    rot[1] = glm::dvec3(-std::sin(r), std::cos(r), 0);
    glm::dmat3 scale(1.0);
    scale[0][0] = s.x;
    scale[1][1] = s.y;
    // Tc' = −C × S × R × C × T × Tc: T applies first.
    return translate2(-c) * scale * rot * translate2(c) * translate2(t);
}

class Resources {
public:
    Resources(const MeshReadOptions& options) : mOptions(options) {}

    Look look(const Node* appearance, const fs::path& baseDir, const std::string& where) {
        Look l;
        if (!appearance) return l;
        const Fields f(*appearance, where, {"material", "texture", "textureTransform"});
        const Node* mat = f.node("material", {"Material"});
        const Node* tex = f.node("texture", {"ImageTexture", "PixelTexture", "MovieTexture"});
        const Node* tt = f.node("textureTransform", {"TextureTransform"});
        glm::vec3 diffuse(1.0f);
        float alpha = 1.0f;
        if (mat) {
            const Fields m(*mat, where,
                           {"ambientIntensity", "diffuseColor", "emissiveColor", "shininess",
                            "specularColor", "transparency"});
            const glm::dvec3 d = m.vec3("diffuseColor", {0.8, 0.8, 0.8});
            diffuse = glm::clamp(glm::vec3(d), 0.0f, 1.0f);
            alpha = float(std::clamp(1.0 - m.number("transparency", 0.0), 0.0, 1.0));
            l.name = mat->def;
        }
        l.base = glm::vec4(diffuse, alpha);
        if (tt) l.texMatrix = textureTransform(*tt, where);
        if (!tex) return l;
        int channels = 0;
        std::string problem;
        TextureRef ref;
        const Fields t(
            *tex, where,
            {"url", "repeatS", "repeatT", "image", "loop", "speed", "startTime", "stopTime"});
        ref.wrapS = t.boolean("repeatS", true) ? TextureWrap::Repeat : TextureWrap::ClampToEdge;
        ref.wrapT = t.boolean("repeatT", true) ? TextureWrap::Repeat : TextureWrap::ClampToEdge;
        ref.flipV = false; // VRML: t = 0 is the bottom of the image
        if (tex->type == "PixelTexture") {
            ref.path = pixelTexture(*tex, t, where, &channels);
        } else if (tex->type == "MovieTexture") {
            problem = "MovieTexture is not read";
        } else {
            const std::vector<std::string> urls = t.strings("url");
            std::string tried;
            for (const std::string& url : urls) {
                if (url.find("://") != std::string::npos || url.rfind("urn:", 0) == 0) continue;
                fs::path at;
                const auto found = detail::findReferencedFile(baseDir, url, &at);
                if (tried.empty()) tried = at.string();
                if (found) {
                    ref.path = found->string();
                    break;
                }
            }
            if (ref.path.empty())
                problem = "texture " +
                          (urls.empty() ? std::string("(no url)") : "'" + urls[0] + "'") +
                          " (ImageTexture at line " + std::to_string(tex->line) + ") not found" +
                          (tried.empty() ? "" : "; looked for '" + tried + "'");
            else
                channels = imageChannels(ref.path, &problem);
        }
        if (!problem.empty()) {
            if (!mOptions.missingTextureColor) throw InputError(where + problem);
            logWarning(where + problem + "; using the missing-texture colour instead");
            l.base *= *mOptions.missingTextureColor;
            return l;
        }
        l.texture = ref;
        if (channels >= 3) {
            l.base = glm::vec4(1.0f, 1.0f, 1.0f, alpha);
            l.useColorNode = false;
        }
        if (channels == 2 || channels == 4) l.base.a = 1.0f; // the texture's alpha is A
        return l;
    }

private:
    /// Number of channels, after checking that OpenImageIO reads the image.
    int imageChannels(const std::string& path, std::string* problem) {
        const auto it = mChannels.find(path);
        if (it != mChannels.end()) return it->second;
        auto in = OIIO::ImageInput::open(path);
        if (!in) {
            *problem = "texture " + path + " cannot be read as an image (" + OIIO::geterror() + ")";
            return 0;
        }
        const int n = in->spec().nchannels;
        in->close();
        return mChannels[path] = n;
    }

    std::string pixelTexture(const Node& tex, const Fields& f, const std::string& where,
                             int* channels) {
        const Value* v = f.get("image");
        if (!v || v->numbers.size() < 3) {
            // The default image is 0 0 0: no texture.
            *channels = 0;
            throw InputError(where + "line " + std::to_string(tex.line) +
                             ": PixelTexture has no image");
        }
        const auto& n = v->numbers;
        const double w = n[0], h = n[1], c = n[2];
        if (w < 1 || h < 1 || c < 1 || c > 4 || w != std::floor(w) || h != std::floor(h) ||
            c != std::floor(c) || w * h > 1e8)
            f.fail(v->line, "PixelTexture.image starts with " + std::to_string(w) + " " +
                                std::to_string(h) + " " + std::to_string(c) +
                                ", not width height components (1..4)");
        const size_t width = size_t(w), height = size_t(h), comps = size_t(c);
        if (n.size() != 3 + width * height)
            f.fail(v->line, "PixelTexture.image declares " + std::to_string(width) + "×" +
                                std::to_string(height) + " pixels but holds " +
                                std::to_string(n.size() - 3));
        // Intensity images become grey RGB(A), so every texture has colour channels.
        const size_t out = comps == 1 ? 3 : comps == 2 ? 4 : comps;
        std::vector<unsigned char> pixels(width * height * out);
        for (size_t j = 0; j < height; ++j)
            for (size_t i = 0; i < width; ++i) {
                const uint64_t p = uint64_t(n[3 + j * width + i]);
                uint8_t b[4] = {0, 0, 0, 0};
                for (size_t k = 0; k < comps; ++k)
                    b[k] = uint8_t(p >> (8 * (comps - 1 - k)));
                // VRML's first row is the bottom one; the PNG's is the top one.
                unsigned char* dst = &pixels[((height - 1 - j) * width + i) * out];
                if (comps <= 2) {
                    dst[0] = dst[1] = dst[2] = b[0];
                    if (comps == 2) dst[3] = b[1];
                } else {
                    std::memcpy(dst, b, comps);
                }
            }
        *channels = int(comps);
        return embedded::storePixels(pixels.data(), int(width), int(height), int(out), where);
    }

    const MeshReadOptions& mOptions;
    std::map<std::string, int> mChannels;
};

// ---------------------------------------------------------------------------------------------
// Geometry of one shape, in its local coordinates

struct ShapeMesh {
    std::vector<glm::dvec3> positions;
    std::vector<glm::uvec3> triangles;
    std::vector<glm::vec2> cornerUv;    ///< 3 per triangle, or empty
    std::vector<glm::vec4> vertexColor; ///< per position, or empty
    std::vector<glm::vec4> faceColor;   ///< per triangle, or empty
};

/// Appends a triangle turned outward (away from `centre`): for convex primitives.
void addOutward(ShapeMesh& m, uint32_t a, uint32_t b, uint32_t c, const glm::vec2* uv,
                const glm::dvec3& centre) {
    const glm::dvec3 &pa = m.positions[a], &pb = m.positions[b], &pc = m.positions[c];
    const glm::dvec3 n = glm::cross(pb - pa, pc - pa);
    if (glm::dot(n, n) == 0.0) return; // a pole's degenerate triangle
    const bool flip = glm::dot(n, (pa + pb + pc) / 3.0 - centre) < 0.0;
    m.triangles.push_back(flip ? glm::uvec3(a, c, b) : glm::uvec3(a, b, c));
    if (uv) {
        m.cornerUv.push_back(uv[0]);
        m.cornerUv.push_back(flip ? uv[2] : uv[1]);
        m.cornerUv.push_back(flip ? uv[1] : uv[2]);
    }
}

/// The angle of VRML's primitives' s coordinate: s = 0 at −Z, increasing counter-clockwise seen
/// from +Y (so s = 0.25 at −X).
glm::dvec2 around(double s) {
    return {-std::sin(2 * kPi * s), -std::cos(2 * kPi * s)};
}

ShapeMesh makeBox(const Fields& f) {
    const glm::dvec3 size = f.vec3("size", {2, 2, 2});
    if (!(size.x > 0 && size.y > 0 && size.z > 0)) f.fail("Box.size must be positive");
    const glm::dvec3 h = size / 2.0;
    ShapeMesh m;
    // Each face: its normal axis and sign, and the axes s and t run along (VRML97 Box figure).
    struct Face {
        glm::dvec3 n, s, t;
    };
    const Face faces[6] = {{{0, 0, 1}, {1, 0, 0}, {0, 1, 0}},  {{0, 0, -1}, {-1, 0, 0}, {0, 1, 0}},
                           {{1, 0, 0}, {0, 0, -1}, {0, 1, 0}}, {{-1, 0, 0}, {0, 0, 1}, {0, 1, 0}},
                           {{0, 1, 0}, {1, 0, 0}, {0, 0, -1}}, {{0, -1, 0}, {1, 0, 0}, {0, 0, 1}}};
    for (const Face& face : faces) {
        const uint32_t base = uint32_t(m.positions.size());
        const glm::vec2 uv[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
        for (const auto& c : uv) {
            const glm::dvec3 p = face.n + (2.0 * c.x - 1.0) * face.s + (2.0 * c.y - 1.0) * face.t;
            m.positions.push_back(p * h);
        }
        const glm::vec2 t0[3] = {uv[0], uv[1], uv[2]}, t1[3] = {uv[0], uv[2], uv[3]};
        addOutward(m, base, base + 1, base + 2, t0, glm::dvec3(0.0));
        addOutward(m, base, base + 2, base + 3, t1, glm::dvec3(0.0));
    }
    return m;
}

/// Side of a cylinder or cone: rings at y = ±height/2 with radii rBottom, rTop.
void addSide(ShapeMesh& m, double rBottom, double rTop, double height) {
    const uint32_t base = uint32_t(m.positions.size());
    for (int j = 0; j <= kSegments; ++j) {
        const glm::dvec2 d = around(double(j) / kSegments);
        m.positions.emplace_back(rBottom * d.x, -height / 2, rBottom * d.y);
        m.positions.emplace_back(rTop * d.x, height / 2, rTop * d.y);
    }
    for (int j = 0; j < kSegments; ++j) {
        const uint32_t b0 = base + 2 * j, t0 = b0 + 1, b1 = b0 + 2, t1 = b0 + 3;
        const float s0 = float(j) / kSegments, s1 = float(j + 1) / kSegments;
        const glm::vec2 uvA[3] = {{s0, 0}, {s1, 0}, {s1, 1}}, uvB[3] = {{s0, 0}, {s1, 1}, {s0, 1}};
        if (rTop == 0.0) {
            const glm::vec2 uvC[3] = {{s0, 0}, {s1, 0}, {(s0 + s1) / 2, 1}};
            addOutward(m, b0, b1, t0, uvC, glm::dvec3(0.0));
            continue;
        }
        addOutward(m, b0, b1, t1, uvA, glm::dvec3(0.0));
        addOutward(m, b0, t1, t0, uvB, glm::dvec3(0.0));
    }
}

/// A cap disc at height y; VRML maps the top "right side up when tilted toward +Z" (t grows
/// toward −Z) and the bottom the other way.
void addCap(ShapeMesh& m, double r, double y, bool top) {
    const uint32_t centre = uint32_t(m.positions.size());
    m.positions.emplace_back(0.0, y, 0.0);
    for (int j = 0; j <= kSegments; ++j) {
        const glm::dvec2 d = around(double(j) / kSegments);
        m.positions.emplace_back(r * d.x, y, r * d.y);
    }
    auto uvOf = [&](const glm::dvec3& p) {
        return glm::vec2(float(0.5 + p.x / (2 * r)),
                         float(top ? 0.5 - p.z / (2 * r) : 0.5 + p.z / (2 * r)));
    };
    // The outward side of a cap is away from the solid's centre, which lies on the y axis.
    const glm::dvec3 inside(0.0, top ? y - 1.0 : y + 1.0, 0.0);
    for (int j = 0; j < kSegments; ++j) {
        const uint32_t a = centre + 1 + j, b = a + 1;
        const glm::vec2 uv[3] = {uvOf(m.positions[centre]), uvOf(m.positions[a]),
                                 uvOf(m.positions[b])};
        addOutward(m, centre, a, b, uv, inside);
    }
}

ShapeMesh makeCylinder(const Fields& f) {
    const double r = f.number("radius", 1.0), h = f.number("height", 2.0);
    if (!(r > 0 && h > 0)) f.fail("Cylinder radius and height must be positive");
    ShapeMesh m;
    if (f.boolean("side", true)) addSide(m, r, r, h);
    if (f.boolean("top", true)) addCap(m, r, h / 2, true);
    if (f.boolean("bottom", true)) addCap(m, r, -h / 2, false);
    return m;
}

ShapeMesh makeCone(const Fields& f) {
    const double r = f.number("bottomRadius", 1.0), h = f.number("height", 2.0);
    if (!(r > 0 && h > 0)) f.fail("Cone bottomRadius and height must be positive");
    ShapeMesh m;
    if (f.boolean("side", true)) addSide(m, r, 0.0, h);
    if (f.boolean("bottom", true)) addCap(m, r, -h / 2, false);
    return m;
}

ShapeMesh makeSphere(const Fields& f) {
    const double r = f.number("radius", 1.0);
    if (!(r > 0)) f.fail("Sphere.radius must be positive");
    ShapeMesh m;
    const int rings = kSegments / 2;
    for (int i = 0; i <= rings; ++i) {
        const double phi = -kPi / 2 + kPi * i / rings;
        for (int j = 0; j <= kSegments; ++j) {
            const glm::dvec2 d = around(double(j) / kSegments);
            if (i == 0 || i == rings) // exact poles, so the pole's slivers are exactly degenerate
                m.positions.emplace_back(0.0, i == 0 ? -r : r, 0.0);
            else
                m.positions.emplace_back(r * std::cos(phi) * d.x, r * std::sin(phi),
                                         r * std::cos(phi) * d.y);
        }
    }
    const uint32_t row = kSegments + 1;
    for (int i = 0; i < rings; ++i)
        for (int j = 0; j < kSegments; ++j) {
            const uint32_t a = i * row + j, b = a + 1, c = a + row + 1, d = a + row;
            const float s0 = float(j) / kSegments, s1 = float(j + 1) / kSegments;
            const float t0 = float(i) / rings, t1 = float(i + 1) / rings;
            const glm::vec2 uvA[3] = {{s0, t0}, {s1, t0}, {s1, t1}};
            const glm::vec2 uvB[3] = {{s0, t0}, {s1, t1}, {s0, t1}};
            addOutward(m, a, b, c, uvA, glm::dvec3(0.0));
            addOutward(m, a, c, d, uvB, glm::dvec3(0.0));
        }
    return m;
}

std::vector<glm::vec4> colorList(const Node* color, const std::string& where) {
    std::vector<glm::vec4> out;
    if (!color) return out;
    const Fields f(*color, where, {"color"});
    const auto& c = f.list("color", 3);
    for (size_t i = 0; i < c.size(); i += 3)
        out.emplace_back(std::clamp(float(c[i]), 0.0f, 1.0f),
                         std::clamp(float(c[i + 1]), 0.0f, 1.0f),
                         std::clamp(float(c[i + 2]), 0.0f, 1.0f), 1.0f);
    return out;
}

std::vector<glm::vec2> texCoordList(const Node* tc, const std::string& where) {
    std::vector<glm::vec2> out;
    if (!tc) return out;
    const Fields f(*tc, where, {"point"});
    const auto& p = f.list("point", 2);
    for (size_t i = 0; i < p.size(); i += 2)
        out.emplace_back(float(p[i]), float(p[i + 1]));
    return out;
}

/// VRML97's default mapping for IndexedFaceSet: the bounding box's longest side is s (0..1),
/// the second longest t (0..its length / the longest); ties prefer X, then Y, then Z.
std::vector<glm::vec2> defaultTexCoords(const std::vector<glm::dvec3>& p) {
    glm::dvec3 lo(1e300), hi(-1e300);
    for (const auto& v : p) {
        lo = glm::min(lo, v);
        hi = glm::max(hi, v);
    }
    const glm::dvec3 size = hi - lo;
    int axes[3] = {0, 1, 2};
    std::stable_sort(axes, axes + 3, [&](int a, int b) { return size[a] > size[b]; });
    const int s = axes[0], t = axes[1];
    const double len = size[s] > 0 ? size[s] : 1.0;
    std::vector<glm::vec2> out;
    out.reserve(p.size());
    for (const auto& v : p)
        out.emplace_back(float((v[s] - lo[s]) / len), float((v[t] - lo[t]) / len));
    return out;
}

/// Ear clipping of one simple polygon (corner positions), in the plane of its Newell normal.
/// Returns triangles as corner indices; falls back to a fan if the polygon is not simple.
std::vector<glm::uvec3> triangulate(const std::vector<glm::dvec3>& pts, bool* fellBack) {
    const size_t n = pts.size();
    std::vector<glm::uvec3> out;
    if (n == 3) return {glm::uvec3(0, 1, 2)};
    glm::dvec3 normal(0.0);
    for (size_t i = 0; i < n; ++i) {
        const glm::dvec3 &a = pts[i], &b = pts[(i + 1) % n];
        normal += glm::dvec3((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x),
                             (a.x - b.x) * (a.y + b.y));
    }
    const int drop = std::fabs(normal.x) > std::fabs(normal.y)
                         ? (std::fabs(normal.x) > std::fabs(normal.z) ? 0 : 2)
                         : (std::fabs(normal.y) > std::fabs(normal.z) ? 1 : 2);
    const double sign = normal[drop] >= 0 ? 1.0 : -1.0;
    std::vector<glm::dvec2> q(n);
    for (size_t i = 0; i < n; ++i)
        q[i] = glm::dvec2(pts[i][(drop + 1) % 3], pts[i][(drop + 2) % 3]);
    auto cross = [](glm::dvec2 o, glm::dvec2 a, glm::dvec2 b) {
        return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
    };
    std::vector<uint32_t> ring(n);
    for (size_t i = 0; i < n; ++i)
        ring[i] = uint32_t(i);
    size_t guard = 0;
    while (ring.size() > 3 && guard++ < 4 * n * n) {
        bool clipped = false;
        const size_t m = ring.size();
        for (size_t i = 0; i < m && !clipped; ++i) {
            const uint32_t a = ring[(i + m - 1) % m], b = ring[i], c = ring[(i + 1) % m];
            if (sign * cross(q[a], q[b], q[c]) <= 0) continue; // reflex or flat
            bool inside = false;
            for (const uint32_t k : ring) {
                if (k == a || k == b || k == c) continue;
                if (sign * cross(q[a], q[b], q[k]) >= 0 && sign * cross(q[b], q[c], q[k]) >= 0 &&
                    sign * cross(q[c], q[a], q[k]) >= 0) {
                    inside = true;
                    break;
                }
            }
            if (inside) continue;
            out.emplace_back(a, b, c);
            ring.erase(ring.begin() + std::ptrdiff_t(i));
            clipped = true;
        }
        if (!clipped) break;
    }
    if (ring.size() == 3) {
        out.emplace_back(ring[0], ring[1], ring[2]);
        return out;
    }
    *fellBack = true;
    out.clear();
    for (uint32_t k = 1; k + 1 < n; ++k)
        out.emplace_back(0, k, k + 1);
    return out;
}

ShapeMesh makeIndexedFaceSet(const Fields& f, const Look& look, const std::string& where,
                             size_t line) {
    const Node* coordNode = f.node("coord", {"Coordinate"});
    ShapeMesh m;
    if (!coordNode) return m;
    const Fields cf(*coordNode, where, {"point"});
    const auto& pts = cf.list("point", 3);
    std::vector<glm::dvec3> coords;
    coords.reserve(pts.size() / 3);
    for (size_t i = 0; i < pts.size(); i += 3)
        coords.emplace_back(pts[i], pts[i + 1], pts[i + 2]);
    const std::vector<int64_t> coordIndex = f.indices("coordIndex");
    const std::vector<int64_t> colorIndex = f.indices("colorIndex");
    const std::vector<int64_t> texCoordIndex = f.indices("texCoordIndex");
    const bool ccw = f.boolean("ccw", true), convex = f.boolean("convex", true);
    const bool colorPerVertex = f.boolean("colorPerVertex", true);
    f.boolean("solid", true);
    f.boolean("normalPerVertex", true);
    f.number("creaseAngle", 0.0);
    f.indices("normalIndex");
    f.node("normal", {"Normal"});
    const std::vector<glm::vec4> colors =
        look.useColorNode ? colorList(f.node("color", {"Color"}), where) : std::vector<glm::vec4>();
    if (!look.useColorNode) f.node("color", {"Color"});
    const bool textured = look.texture.has_value();
    std::vector<glm::vec2> texCoords =
        texCoordList(f.node("texCoord", {"TextureCoordinate"}), where);
    const bool defaultMapping = textured && texCoords.empty();
    if (defaultMapping) texCoords = defaultTexCoords(coords);

    auto bad = [&](const std::string& what) {
        throw InputError(where + "line " + std::to_string(line) + ": IndexedFaceSet: " + what);
    };
    // Per-vertex colours split a coordinate where its corners' colours differ.
    // Without per-vertex colours a coordinate is one vertex (a flat table); with them, one
    // vertex per (coordinate, colour) pair.
    std::unordered_map<uint64_t, uint32_t> vertexOf;
    std::vector<uint32_t> plain(coords.size(), UINT32_MAX);
    auto vertex = [&](int64_t c, int64_t color) {
        if (color < 0) {
            uint32_t& v = plain[size_t(c)];
            if (v == UINT32_MAX) {
                v = uint32_t(m.positions.size());
                m.positions.push_back(coords[size_t(c)]);
            }
            return v;
        }
        const uint64_t key = (uint64_t(uint32_t(c)) << 32) | uint32_t(color + 1);
        const auto it = vertexOf.find(key);
        if (it != vertexOf.end()) return it->second;
        const uint32_t v = uint32_t(m.positions.size());
        m.positions.push_back(coords[size_t(c)]);
        if (color >= 0) m.vertexColor.push_back(colors[size_t(color)]);
        vertexOf.emplace(key, v);
        return v;
    };
    const bool perVertexColor = !colors.empty() && colorPerVertex;
    const bool perFaceColor = !colors.empty() && !colorPerVertex;
    size_t face = 0, start = 0;
    bool fellBack = false;
    std::vector<glm::dvec3> polygon;
    for (size_t i = 0; i <= coordIndex.size(); ++i) {
        if (i < coordIndex.size() && coordIndex[i] >= 0) continue;
        if (i < coordIndex.size() && coordIndex[i] < -1)
            bad("coordIndex holds " + std::to_string(coordIndex[i]) + " (only -1 ends a face)");
        const size_t n = i - start;
        if (n >= 3) {
            polygon.clear();
            for (size_t k = start; k < i; ++k) {
                if (size_t(coordIndex[k]) >= coords.size())
                    bad("coordIndex " + std::to_string(k) + " is " + std::to_string(coordIndex[k]) +
                        ", but there are " + std::to_string(coords.size()) + " points");
                polygon.push_back(coords[size_t(coordIndex[k])]);
            }
            int64_t faceColor = -1;
            if (perFaceColor) {
                faceColor = colorIndex.empty() ? int64_t(face)
                                               : (face < colorIndex.size() ? colorIndex[face] : -2);
                if (faceColor < 0 || size_t(faceColor) >= colors.size())
                    bad("face " + std::to_string(face) + " has colour " +
                        std::to_string(faceColor) + ", but there are " +
                        std::to_string(colors.size()) + " colours");
            }
            std::vector<uint32_t> corner(n);
            std::vector<glm::vec2> uv(textured ? n : 0);
            for (size_t k = 0; k < n; ++k) {
                const int64_t c = coordIndex[start + k];
                int64_t color = -1;
                if (perVertexColor) {
                    color = colorIndex.empty()
                                ? c
                                : (start + k < colorIndex.size() ? colorIndex[start + k] : -2);
                    if (color < 0 || size_t(color) >= colors.size())
                        bad("corner " + std::to_string(start + k) + " has colour " +
                            std::to_string(color) + ", but there are " +
                            std::to_string(colors.size()) + " colours");
                }
                corner[k] = vertex(c, color);
                if (textured) {
                    const int64_t t =
                        texCoordIndex.empty() || defaultMapping
                            ? c
                            : (start + k < texCoordIndex.size() ? texCoordIndex[start + k] : -2);
                    if (t < 0 || size_t(t) >= texCoords.size())
                        bad("corner " + std::to_string(start + k) + " has texture coordinate " +
                            std::to_string(t) + ", but there are " +
                            std::to_string(texCoords.size()));
                    uv[k] = texCoords[size_t(t)];
                }
            }
            const std::vector<glm::uvec3> tris =
                convex ? [&] {
                    std::vector<glm::uvec3> fan;
                    for (uint32_t k = 1; k + 1 < n; ++k)
                        fan.emplace_back(0, k, k + 1);
                    return fan;
                }()
                       : triangulate(polygon, &fellBack);
            for (glm::uvec3 t : tris) {
                if (!ccw) std::swap(t[1], t[2]);
                m.triangles.emplace_back(corner[t[0]], corner[t[1]], corner[t[2]]);
                if (textured)
                    for (int k = 0; k < 3; ++k)
                        m.cornerUv.push_back(uv[t[k]]);
                if (perFaceColor) m.faceColor.push_back(colors[size_t(faceColor)]);
            }
        }
        ++face;
        start = i + 1;
    }
    if (fellBack)
        logWarning(where + "line " + std::to_string(line) +
                   ": IndexedFaceSet has a non-convex face that is not a simple polygon; "
                   "it was fanned");
    return m;
}

ShapeMesh makeElevationGrid(const Fields& f, const Look& look, const std::string& where) {
    const double xd = f.number("xDimension", 0), zd = f.number("zDimension", 0);
    const double xs = f.number("xSpacing", 1.0), zs = f.number("zSpacing", 1.0);
    if (xd < 0 || zd < 0 || xd != std::floor(xd) || zd != std::floor(zd) || xd * zd > 1e8)
        f.fail("ElevationGrid dimensions must be whole numbers >= 0");
    const size_t nx = size_t(xd), nz = size_t(zd);
    const auto& height = f.list("height", 1);
    if (height.size() != nx * nz)
        f.fail("ElevationGrid has " + std::to_string(height.size()) + " heights for " +
               std::to_string(nx) + " × " + std::to_string(nz) + " points");
    const bool ccw = f.boolean("ccw", true), colorPerVertex = f.boolean("colorPerVertex", true);
    f.boolean("solid", true);
    f.boolean("normalPerVertex", true);
    f.number("creaseAngle", 0.0);
    f.node("normal", {"Normal"});
    const std::vector<glm::vec4> colors =
        look.useColorNode ? colorList(f.node("color", {"Color"}), where) : std::vector<glm::vec4>();
    std::vector<glm::vec2> tex = texCoordList(f.node("texCoord", {"TextureCoordinate"}), where);
    ShapeMesh m;
    if (nx < 2 || nz < 2) return m;
    const size_t quads = (nx - 1) * (nz - 1);
    if (!colors.empty() && colors.size() < (colorPerVertex ? nx * nz : quads))
        f.fail("ElevationGrid has " + std::to_string(colors.size()) + " colours, fewer than its " +
               (colorPerVertex ? "points" : "quads"));
    if (!tex.empty() && tex.size() < nx * nz)
        f.fail("ElevationGrid has fewer texture coordinates than points");
    for (size_t j = 0; j < nz; ++j)
        for (size_t i = 0; i < nx; ++i) {
            m.positions.emplace_back(double(i) * xs, height[i + j * nx], double(j) * zs);
            if (!colors.empty() && colorPerVertex) m.vertexColor.push_back(colors[i + j * nx]);
        }
    const bool textured = look.texture.has_value();
    auto uvOf = [&](size_t i, size_t j) {
        return tex.empty() ? glm::vec2(float(i) / float(nx - 1), float(j) / float(nz - 1))
                           : tex[i + j * nx];
    };
    for (size_t j = 0; j + 1 < nz; ++j)
        for (size_t i = 0; i + 1 < nx; ++i) {
            // Counter-clockwise seen from +Y: (i,j) → (i,j+1) → (i+1,j+1) → (i+1,j).
            const size_t c[4][2] = {{i, j}, {i, j + 1}, {i + 1, j + 1}, {i + 1, j}};
            const int tris[2][3] = {{0, 1, 2}, {0, 2, 3}};
            for (const auto& t : tris) {
                int k[3] = {t[0], t[1], t[2]};
                if (!ccw) std::swap(k[1], k[2]);
                m.triangles.emplace_back(uint32_t(c[k[0]][0] + c[k[0]][1] * nx),
                                         uint32_t(c[k[1]][0] + c[k[1]][1] * nx),
                                         uint32_t(c[k[2]][0] + c[k[2]][1] * nx));
                if (textured)
                    for (int q = 0; q < 3; ++q)
                        m.cornerUv.push_back(uvOf(c[k[q]][0], c[k[q]][1]));
                if (!colors.empty() && !colorPerVertex)
                    m.faceColor.push_back(colors[i + j * (nx - 1)]);
            }
        }
    return m;
}

/// Rotation of an axis–angle (x, y, z, angle) applied to v.
glm::dvec3 rotateBy(const glm::dvec4& r, const glm::dvec3& v) {
    const glm::dvec3 axis(r.x, r.y, r.z);
    const double len = glm::length(axis);
    if (len == 0.0 || r.w == 0.0) return v;
    const glm::dvec3 k = axis / len;
    const double c = std::cos(r.w), s = std::sin(r.w);
    return v * c + glm::cross(k, v) * s + k * glm::dot(k, v) * (1.0 - c);
}

/// VRML97 §6.18 Extrusion: the crossSection (in x, z), scaled and oriented per spine point, is
/// placed in that point's spine-aligned cross-section plane (Y along the spine, Z from the
/// spine's bend, X = Y × Z); the sides join consecutive rings, the caps close the ends. Texture:
/// s along the cross-section, t along the spine (both by length); caps by the cross-section's
/// bounding box. A closed result is turned outward; an open one follows ccw.
ShapeMesh makeExtrusion(const Fields& f, const Look& look) {
    auto pairs = [&](const char* name, std::vector<double> dflt) {
        const std::vector<double>& v = f.list(name, 2);
        std::vector<glm::dvec2> out;
        const std::vector<double>& src = f.get(name) ? v : dflt;
        for (size_t i = 0; i + 1 < src.size(); i += 2)
            out.emplace_back(src[i], src[i + 1]);
        return out;
    };
    const std::vector<glm::dvec2> cross = pairs("crossSection", {1, 1, 1, -1, -1, -1, -1, 1, 1, 1});
    std::vector<glm::dvec2> scale = pairs("scale", {1, 1});
    std::vector<glm::dvec3> spine;
    {
        const std::vector<double> d = {0, 0, 0, 0, 1, 0};
        const std::vector<double>& v = f.get("spine") ? f.list("spine", 3) : d;
        for (size_t i = 0; i + 2 < v.size(); i += 3)
            spine.emplace_back(v[i], v[i + 1], v[i + 2]);
    }
    std::vector<glm::dvec4> orient;
    {
        const std::vector<double> d = {0, 0, 1, 0};
        const std::vector<double>& v = f.get("orientation") ? f.list("orientation", 4) : d;
        for (size_t i = 0; i + 3 < v.size(); i += 4)
            orient.emplace_back(v[i], v[i + 1], v[i + 2], v[i + 3]);
    }
    const bool beginCap = f.boolean("beginCap", true), endCap = f.boolean("endCap", true);
    const bool ccw = f.boolean("ccw", true), convex = f.boolean("convex", true);
    f.boolean("solid", true);
    f.number("creaseAngle", 0.0);
    ShapeMesh m;
    const size_t ns = spine.size(), nc = cross.size();
    if (ns < 2 || nc < 2 || scale.empty() || orient.empty()) return m;
    if (scale.size() != 1 && scale.size() < ns)
        f.fail("Extrusion has " + std::to_string(scale.size()) + " scales for " +
               std::to_string(ns) + " spine points");
    if (orient.size() != 1 && orient.size() < ns)
        f.fail("Extrusion has " + std::to_string(orient.size()) + " orientations for " +
               std::to_string(ns) + " spine points");
    const bool closedSpine = spine.front() == spine.back();
    const bool closedCross = cross.front() == cross.back();

    // The cross-section planes.
    std::vector<glm::dvec3> Y(ns), Z(ns);
    for (size_t i = 0; i < ns; ++i) {
        const bool end = i == 0 || i == ns - 1;
        if (closedSpine && end && ns > 2) {
            Y[i] = spine[1] - spine[ns - 2];
            Z[i] = glm::cross(spine[1] - spine[0], spine[ns - 2] - spine[0]);
        } else if (i == 0) {
            Y[i] = spine[1] - spine[0];
        } else if (i == ns - 1) {
            Y[i] = spine[ns - 1] - spine[ns - 2];
        } else {
            Y[i] = spine[i + 1] - spine[i - 1];
            Z[i] = glm::cross(spine[i + 1] - spine[i], spine[i - 1] - spine[i]);
        }
    }
    if (!closedSpine && ns > 2) {
        Z[0] = Z[1];
        Z[ns - 1] = Z[ns - 2];
    }
    for (size_t i = 0; i < ns; ++i) // coincident spine points: the previous direction
        if (glm::length(Y[i]) == 0.0) Y[i] = i > 0 ? Y[i - 1] : glm::dvec3(0, 1, 0);
    bool anyZ = false;
    for (size_t i = 0; i < ns; ++i) {
        if (glm::length(Z[i]) == 0.0) {
            if (i > 0 && anyZ) Z[i] = Z[i - 1];
            continue;
        }
        if (anyZ && glm::dot(Z[i], Z[i - 1]) < 0) Z[i] = -Z[i];
        anyZ = true;
    }
    if (!anyZ) {
        // A straight spine: the rotation that takes +Y to the spine's direction takes +Z along.
        const glm::dvec3 y = glm::normalize(Y[0]);
        const glm::dvec3 axis = glm::cross(glm::dvec3(0, 1, 0), y);
        const double angle = std::acos(std::clamp(y.y, -1.0, 1.0));
        const glm::dvec3 z = glm::length(axis) > 0
                                 ? rotateBy(glm::dvec4(axis, angle), glm::dvec3(0, 0, 1))
                                 : glm::dvec3(0, 0, y.y >= 0 ? 1 : -1);
        for (auto& v : Z)
            v = z;
    } else {
        for (size_t i = 0; i < ns; ++i) // leading points without a bend take the first bend
            if (glm::length(Z[i]) == 0.0)
                for (size_t k = i + 1; k < ns; ++k)
                    if (glm::length(Z[k]) > 0) {
                        Z[i] = Z[k];
                        break;
                    }
    }

    // Rings of points, s and t by length.
    std::vector<double> sLen(nc, 0.0), tLen(ns, 0.0);
    for (size_t j = 1; j < nc; ++j)
        sLen[j] = sLen[j - 1] + glm::length(cross[j] - cross[j - 1]);
    for (size_t i = 1; i < ns; ++i)
        tLen[i] = tLen[i - 1] + glm::length(spine[i] - spine[i - 1]);
    const double sTotal = sLen.back() > 0 ? sLen.back() : 1.0;
    const double tTotal = tLen.back() > 0 ? tLen.back() : 1.0;
    auto ringPoint = [&](size_t i, size_t j) {
        const glm::dvec3 y = glm::normalize(Y[i]), z = glm::normalize(Z[i]);
        const glm::dvec3 x = glm::cross(y, z);
        const glm::dvec2 sc = scale[scale.size() == 1 ? 0 : i];
        const glm::dvec3 local = rotateBy(orient[orient.size() == 1 ? 0 : i],
                                          glm::dvec3(cross[j].x * sc.x, 0.0, cross[j].y * sc.y));
        return spine[i] + x * local.x + y * local.y + z * local.z;
    };
    for (size_t i = 0; i < ns; ++i)
        for (size_t j = 0; j < nc; ++j)
            m.positions.push_back(ringPoint(i, j));
    const bool textured = look.texture.has_value();
    auto uvOf = [&](size_t i, size_t j) {
        return glm::vec2(float(sLen[j] / sTotal), float(tLen[i] / tTotal));
    };
    for (size_t i = 0; i + 1 < ns; ++i)
        for (size_t j = 0; j + 1 < nc; ++j) {
            const size_t c[4][2] = {{i, j}, {i, j + 1}, {i + 1, j + 1}, {i + 1, j}};
            for (const auto& t : {std::array<int, 3>{0, 1, 2}, std::array<int, 3>{0, 2, 3}}) {
                m.triangles.emplace_back(uint32_t(c[t[0]][0] * nc + c[t[0]][1]),
                                         uint32_t(c[t[1]][0] * nc + c[t[1]][1]),
                                         uint32_t(c[t[2]][0] * nc + c[t[2]][1]));
                if (textured)
                    for (const int k : t)
                        m.cornerUv.push_back(uvOf(c[k][0], c[k][1]));
            }
        }
    // Caps: the begin cap walks the cross-section backwards, the end cap forwards, so each
    // cap's edges run against the sides' and the surface is consistently oriented.
    const size_t capPoints = closedCross ? nc - 1 : nc;
    glm::dvec2 lo(1e300), hi(-1e300);
    for (const auto& c : cross) {
        lo = glm::min(lo, c);
        hi = glm::max(hi, c);
    }
    const double capSize = std::max({hi.x - lo.x, hi.y - lo.y, 1e-300});
    auto addCap = [&](size_t ring, bool forward) {
        if (capPoints < 3) return;
        std::vector<uint32_t> idx;
        std::vector<glm::dvec3> pts;
        for (size_t k = 0; k < capPoints; ++k) {
            const size_t j = forward ? k : capPoints - 1 - k;
            idx.push_back(uint32_t(ring * nc + j));
            pts.push_back(m.positions[ring * nc + j]);
        }
        bool fellBack = false;
        std::vector<glm::uvec3> tris;
        if (convex)
            for (uint32_t k = 1; k + 1 < capPoints; ++k)
                tris.emplace_back(0, k, k + 1);
        else
            tris = triangulate(pts, &fellBack);
        for (const auto& t : tris) {
            m.triangles.emplace_back(idx[t[0]], idx[t[1]], idx[t[2]]);
            if (textured)
                for (int k = 0; k < 3; ++k) {
                    const glm::dvec2 c = cross[(idx[t[k]]) % nc];
                    m.cornerUv.emplace_back(float((c.x - lo.x) / capSize),
                                            float((c.y - lo.y) / capSize));
                }
        }
    };
    if (beginCap && !closedSpine) addCap(0, false);
    if (endCap && !closedSpine) addCap(ns - 1, true);
    const bool closed = closedCross && (closedSpine || (beginCap && endCap));
    bool flip = !ccw;
    if (closed) {
        double volume = 0;
        for (const auto& t : m.triangles)
            volume += glm::dot(m.positions[t[0]], glm::cross(m.positions[t[1]], m.positions[t[2]]));
        flip = volume < 0;
    }
    if (flip)
        for (size_t f = 0; f < m.triangles.size(); ++f) {
            std::swap(m.triangles[f][1], m.triangles[f][2]);
            if (textured) std::swap(m.cornerUv[3 * f + 1], m.cornerUv[3 * f + 2]);
        }
    return m;
}

// ---------------------------------------------------------------------------------------------
// Parts

class PartBuilder {
public:
    PartBuilder(std::string name, const std::string& sourceFile) {
        mPart.name = std::move(name);
        mPart.sourceFile = sourceFile;
    }

    void add(const ShapeMesh& s, const Look& look, const glm::dmat4& world) {
        if (s.triangles.empty()) return;
        const bool mirrored = glm::determinant(glm::dmat3(world)) < 0.0;
        const size_t base = mPart.positions.size();
        const size_t faces = mPart.triangles.size();
        if (!s.vertexColor.empty() && !mHasVertexColors) {
            mPart.vertexColors.assign(base, glm::vec4(1.0f));
            mHasVertexColors = true;
        }
        if (!s.faceColor.empty() && !mHasFaceColors) {
            mPart.faceColors.assign(faces, glm::vec4(1.0f));
            mHasFaceColors = true;
        }
        if (!s.cornerUv.empty() && !mHasUv) {
            mPart.cornerTexcoords.assign(3 * faces, glm::vec2(0.0f));
            mHasUv = true;
        }
        for (const auto& p : s.positions)
            mPart.positions.push_back(glm::dvec3(world * glm::dvec4(p, 1.0)));
        if (mHasVertexColors) {
            if (s.vertexColor.empty())
                mPart.vertexColors.insert(mPart.vertexColors.end(), s.positions.size(),
                                          glm::vec4(1.0f));
            else
                mPart.vertexColors.insert(mPart.vertexColors.end(), s.vertexColor.begin(),
                                          s.vertexColor.end());
        }
        const int material = materialFor(look);
        for (size_t f = 0; f < s.triangles.size(); ++f) {
            glm::uvec3 t = s.triangles[f] + glm::uvec3(uint32_t(base));
            glm::vec2 uv[3] = {glm::vec2(0.0f), glm::vec2(0.0f), glm::vec2(0.0f)};
            if (!s.cornerUv.empty())
                for (int k = 0; k < 3; ++k) {
                    const glm::vec2 raw = s.cornerUv[3 * f + size_t(k)];
                    const glm::dvec3 tc = look.texMatrix * glm::dvec3(raw, 1.0);
                    uv[k] = glm::vec2(float(tc.x), float(tc.y));
                }
            if (mirrored) {
                std::swap(t[1], t[2]);
                std::swap(uv[1], uv[2]);
            }
            mPart.triangles.push_back(t);
            mPart.faceMaterial.push_back(material);
            if (mHasUv) mPart.cornerTexcoords.insert(mPart.cornerTexcoords.end(), uv, uv + 3);
            if (mHasFaceColors)
                mPart.faceColors.push_back(s.faceColor.empty() ? glm::vec4(1.0f) : s.faceColor[f]);
        }
    }

    bool empty() const { return mPart.triangles.empty(); }
    MeshPart take() { return std::move(mPart); }

private:
    int materialFor(const Look& look) {
        const auto it = mMaterials.find(look);
        if (it != mMaterials.end()) return it->second;
        Material m;
        m.name =
            look.name.empty() ? "material " + std::to_string(mPart.materials.size()) : look.name;
        m.baseColor = look.base;
        if (look.texture) {
            int slot = -1;
            for (size_t i = 0; i < mPart.textures.size(); ++i) {
                const TextureRef& t = mPart.textures[i];
                if (t.path == look.texture->path && t.wrapS == look.texture->wrapS &&
                    t.wrapT == look.texture->wrapT)
                    slot = int(i);
            }
            if (slot < 0) {
                slot = int(mPart.textures.size());
                mPart.textures.push_back(*look.texture);
            }
            m.texture = slot;
        }
        const int index = int(mPart.materials.size());
        mPart.materials.push_back(m);
        mMaterials.emplace(look, index);
        return index;
    }

    MeshPart mPart;
    bool mHasVertexColors = false, mHasFaceColors = false, mHasUv = false;
    std::map<Look, int> mMaterials;
};

// ---------------------------------------------------------------------------------------------
// The scene walk

glm::dmat4 rotation(const std::vector<double>& r) {
    const glm::dvec3 axis(r[0], r[1], r[2]);
    const double len = glm::length(axis);
    if (len == 0.0 || r[3] == 0.0) return glm::dmat4(1.0);
    return glm::rotate(glm::dmat4(1.0), r[3], axis / len);
}

class SceneReader {
public:
    SceneReader(const std::string& path, const MeshReadOptions& options)
        : mPath(path), mOptions(options), mResources(options) {}

    std::vector<MeshPart> read() {
        std::vector<MeshPart> parts;
        if (!mOptions.splitParts) {
            PartBuilder whole(fs::path(mPath).stem().string(), mPath);
            mPartsOut = nullptr;
            mWhole = &whole;
            file(mPath, glm::dmat4(1.0), /*topLevel=*/true);
            if (!whole.empty()) parts.push_back(whole.take());
        } else {
            mPartsOut = &parts;
            file(mPath, glm::dmat4(1.0), true);
        }
        if (parts.empty())
            detail::failMesh(mPath, "the scene holds no surfaces (no IndexedFaceSet, Box, "
                                    "Sphere, Cylinder, Cone or ElevationGrid with faces)");
        return parts;
    }

private:
    struct Context {
        const std::string* file; ///< the .wrl the node came from
        std::string where;       ///< "read mesh: FILE: "
        fs::path baseDir;
    };

    void file(const std::string& path, const glm::dmat4& m, bool topLevel) {
        std::error_code ec;
        const fs::path canonical = fs::weakly_canonical(path, ec);
        for (const auto& open : mOpenFiles)
            if (open == canonical)
                detail::failMesh(mPath, "the Inline of " + path +
                                            " includes a file that includes it (a cyclic Inline)");
        if (mOpenFiles.size() > 32) detail::failMesh(mPath, "Inlines nest deeper than 32 files");
        mOpenFiles.push_back(canonical);
        const std::string text = readVrmlFile(path);
        auto roots = vrml::parseVrml(text, path);
        mFileNames.push_back(std::make_unique<std::string>(path));
        Context ctx{mFileNames.back().get(), "read mesh: " + path + ": ",
                    fs::path(path).parent_path()};
        for (const auto& n : roots) {
            if (!isChildNode(n->type))
                throw InputError(ctx.where + "line " + std::to_string(n->line) + ": " + n->type +
                                 " cannot stand at the top level of a scene (it is not a "
                                 "children node)");
            node(*n, m, ctx, topLevel);
        }
        mOpenFiles.pop_back();
    }

    /// A node where children go. At the top level, named nodes and Shapes open a new part.
    void node(const Node& n, const glm::dmat4& m, const Context& ctx, bool topLevel) {
        if (!isChildNode(n.type))
            throw InputError(ctx.where + "line " + std::to_string(n.line) + ": " + n.type +
                             " cannot be a child of a grouping node");
        if (topLevel && mPartsOut && (!n.def.empty() || n.type == "Shape")) {
            std::string name = !n.def.empty() ? n.def : "Shape " + std::to_string(++mShapeCount);
            if (const int k = ++mNames[name]; k > 1) name += " #" + std::to_string(k);
            PartBuilder b(name, mPath);
            mCurrent = &b;
            walk(n, m, ctx, /*topLevel=*/false);
            mCurrent = nullptr;
            if (!b.empty()) mPartsOut->push_back(b.take());
            return;
        }
        walk(n, m, ctx, topLevel);
    }

    void children(const Fields& f, const char* field, const glm::dmat4& m, const Context& ctx,
                  bool topLevel) {
        for (const Node* c : f.nodes(field))
            node(*c, m, ctx, topLevel);
    }

    void walk(const Node& n, const glm::dmat4& m, const Context& ctx, bool topLevel) {
        if (++mDepth > 512) detail::failMesh(mPath, "the scene nests deeper than 512 levels");
        // A USE shares a node, so the instances can double at every level: bound them.
        if (++mWalked > 10000000)
            detail::failMesh(mPath, "the scene expands to more than 10 million node instances "
                                    "(USE of USE of …)");
        const std::string& t = n.type;
        if (t == "Transform") {
            const Fields f(n, ctx.where,
                           {"children", "translation", "rotation", "scale", "scaleOrientation",
                            "center", "bboxCenter", "bboxSize", "addChildren", "removeChildren"});
            const glm::dvec3 tr = f.vec3("translation", {0, 0, 0});
            const glm::dvec3 c = f.vec3("center", {0, 0, 0});
            const glm::dvec3 s = f.vec3("scale", {1, 1, 1});
            const glm::dmat4 r = rotation(f.numbers("rotation", 4, {0, 0, 1, 0}));
            const glm::dmat4 sr = rotation(f.numbers("scaleOrientation", 4, {0, 0, 1, 0}));
            const glm::dmat4 local = glm::translate(glm::dmat4(1.0), tr) *
                                     glm::translate(glm::dmat4(1.0), c) * r * sr *
                                     glm::scale(glm::dmat4(1.0), s) * glm::transpose(sr) *
                                     glm::translate(glm::dmat4(1.0), -c);
            children(f, "children", m * local, ctx, topLevel);
        } else if (t == "Group" || t == "Billboard" || t == "Anchor") {
            const Fields f(n, ctx.where,
                           {"children", "bboxCenter", "bboxSize", "axisOfRotation", "url",
                            "description", "parameter", "addChildren", "removeChildren"});
            children(f, "children", m, ctx, topLevel);
        } else if (t == "Collision") {
            const Fields f(n, ctx.where,
                           {"children", "bboxCenter", "bboxSize", "collide", "proxy", "addChildren",
                            "removeChildren"});
            children(f, "children", m, ctx, topLevel);
        } else if (t == "Switch") {
            const Fields f(n, ctx.where, {"choice", "whichChoice"});
            const double which = f.number("whichChoice", -1);
            const auto choice = f.nodes("choice");
            if (which >= 0 && which < double(choice.size()))
                node(*choice[size_t(which)], m, ctx, topLevel);
        } else if (t == "LOD") {
            const Fields f(n, ctx.where, {"level", "center", "range"});
            const auto level = f.nodes("level");
            if (!level.empty()) node(*level[0], m, ctx, topLevel);
        } else if (t == "Inline") {
            const Fields f(n, ctx.where, {"url", "bboxCenter", "bboxSize"});
            const std::vector<std::string> urls = f.strings("url");
            std::optional<fs::path> found;
            for (const std::string& url : urls) {
                if (url.find("://") != std::string::npos || url.rfind("urn:", 0) == 0) continue;
                found = detail::findReferencedFile(ctx.baseDir, url);
                if (found) break;
            }
            if (!found)
                throw InputError(ctx.where + "line " + std::to_string(n.line) + ": Inline '" +
                                 (urls.empty() ? std::string() : urls[0]) +
                                 "' names no file that exists");
            file(found->string(), m, topLevel);
        } else if (t == "Shape") {
            shape(n, m, ctx);
        }
        // Other child nodes (lights, sensors, viewpoints, scripts, sounds…) print nothing.
        --mDepth;
    }

    void shape(const Node& n, const glm::dmat4& m, const Context& ctx) {
        const Fields f(n, ctx.where, {"appearance", "geometry"});
        const Node* app = f.node("appearance", {"Appearance"});
        const Node* geo = f.node("geometry", {});
        if (!geo) return;
        if (!geo->type.empty() && isChildNode(geo->type))
            throw InputError(ctx.where + "line " + std::to_string(geo->line) + ": " + geo->type +
                             " is not a geometry node");
        const Look look = mResources.look(app, ctx.baseDir, ctx.where);
        const std::string& g = geo->type;
        ShapeMesh mesh;
        if (g == "IndexedFaceSet") {
            const Fields gf(*geo, ctx.where,
                            {"coord", "coordIndex", "texCoord", "texCoordIndex", "color",
                             "colorIndex", "colorPerVertex", "normal", "normalIndex",
                             "normalPerVertex", "ccw", "solid", "convex", "creaseAngle",
                             "set_coordIndex", "set_colorIndex", "set_normalIndex",
                             "set_texCoordIndex"});
            mesh = makeIndexedFaceSet(gf, look, ctx.where, geo->line);
        } else if (g == "Box") {
            mesh = makeBox(Fields(*geo, ctx.where, {"size"}));
        } else if (g == "Sphere") {
            mesh = makeSphere(Fields(*geo, ctx.where, {"radius"}));
        } else if (g == "Cylinder") {
            mesh = makeCylinder(
                Fields(*geo, ctx.where, {"radius", "height", "side", "top", "bottom"}));
        } else if (g == "Cone") {
            mesh = makeCone(Fields(*geo, ctx.where, {"bottomRadius", "height", "side", "bottom"}));
        } else if (g == "ElevationGrid") {
            const Fields gf(*geo, ctx.where,
                            {"xDimension", "zDimension", "xSpacing", "zSpacing", "height", "color",
                             "colorPerVertex", "normal", "normalPerVertex", "texCoord", "ccw",
                             "solid", "creaseAngle", "set_height"});
            mesh = makeElevationGrid(gf, look, ctx.where);
        } else if (g == "Extrusion") {
            const Fields gf(*geo, ctx.where,
                            {"beginCap", "ccw", "convex", "creaseAngle", "crossSection", "endCap",
                             "orientation", "scale", "solid", "spine", "set_crossSection",
                             "set_orientation", "set_scale", "set_spine"});
            mesh = makeExtrusion(gf, look);
        } else {
            logWarning(ctx.where + "line " + std::to_string(geo->line) + ": " + g +
                       " is not a surface and is left out");
            return;
        }
        // Colours of primitives without a Color node: the look's factor alone.
        PartBuilder* b = mCurrent ? mCurrent : mWhole;
        if (!b) {
            // A Shape below an unnamed top-level group that is not itself named: its own part.
            std::string name = "Shape " + std::to_string(++mShapeCount);
            if (const int k = ++mNames[name]; k > 1) name += " #" + std::to_string(k);
            PartBuilder own(name, mPath);
            own.add(mesh, look, m);
            if (!own.empty()) mPartsOut->push_back(own.take());
            return;
        }
        b->add(mesh, look, m);
    }

    std::string mPath;
    const MeshReadOptions& mOptions;
    Resources mResources;
    std::vector<MeshPart>* mPartsOut = nullptr;
    PartBuilder* mWhole = nullptr;
    PartBuilder* mCurrent = nullptr;
    std::vector<fs::path> mOpenFiles;
    std::vector<std::unique_ptr<std::string>> mFileNames;
    std::map<std::string, int> mNames;
    int mShapeCount = 0;
    int mDepth = 0;
    size_t mWalked = 0;
};

class VrmlReader final : public MeshReader {
public:
    std::vector<std::string> extensions() const override { return {"wrl", "wrz", "wrl.gz"}; }

    std::vector<MeshPart> read(const std::string& path,
                               const MeshReadOptions& options) const override {
        return SceneReader(path, options).read();
    }
};

const Registrar<MeshReaderRegistry> sRegister("vrml",
                                              [] { return std::make_unique<VrmlReader>(); });

} // namespace
} // namespace metamer
