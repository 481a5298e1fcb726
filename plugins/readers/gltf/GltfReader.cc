// Reader "gltf": glTF 2.0 scenes, .gltf (JSON with external or data: buffers) and .glb (binary),
// parsed by tinygltf; every accessor is bounds-checked here (GltfAccessors.h) before it is read.
//
// What a file becomes
// -------------------
// * Geometry: the default scene (else scene 0, else every root node) is walked; each node's
//   matrix or translation·rotation·scale is applied down the tree, and a mesh used by several
//   nodes is instanced each time. A mirroring transform (negative determinant) reverses each
//   triangle so triangles stay counter-clockwise outward. Modes TRIANGLES, TRIANGLE_STRIP and
//   TRIANGLE_FAN are read (degenerate strip/fan triangles, the usual strip joints, are dropped);
//   POINTS and LINES* are skipped with a warning. Indexed and non-indexed primitives, unsigned
//   byte/short/int indices, byteStride, sparse accessors and accessors without a bufferView (all
//   zeros) are read. Morph targets and skins are ignored (the base shape at the node's transform).
// * Parts: MeshReadOptions::splitParts gives one MeshPart per mesh instance (node × mesh), named
//   after the node, else the mesh, else "node N"; all primitives of the mesh go into that part
//   with per-face materials. Without splitParts the whole scene is one part named after the file.
//
// Colour (glTF 2.0: mesh attributes and metallic-roughness material; Mesh.h multiplies sRGB)
// -------------------------------------------------------------------------------
// * COLOR_0 is "RGB or RGBA vertex color linear multiplier" (VEC3/VEC4; float or normalised
//   unsigned byte/short), and baseColorFactor is linear too; Metamer's RGB is sRGB, so both go
//   through the sRGB transfer function (clamped to 0..1 first). A is never converted. Base colour
//   textures are sRGB-encoded by the spec, so TextureRefs are used as they are. glTF multiplies
//   in linear light and Metamer multiplies sRGB values: the same for any one source, and close
//   to it for products (the sRGB curve is nearly a power law).
// * A primitive without a material gets glTF's default material: white, A = 1, and OPAQUE (a
//   Material named "default" with AlphaMode::Opaque), so its COLOR_0's A does not print (the
//   AssetGenerator vertex-colour files 03-05 have such alpha).
// * baseColorTexture → TextureRef with the sampler's wrapS/wrapT (10497 repeat, 33071 clamp,
//   33648 mirrored; no sampler = repeat) and flipV = true (glTF's uv origin is the image's top
//   left). Its texCoord picks TEXCOORD_n; a primitive without that set uses the material without
//   its texture (warning). KHR_texture_transform is ignored with a warning.
// * alphaMode and alphaCutoff become Material::alphaMode and alphaCutoff (A is translucency for
//   printing). The factor's A and COLOR_0's A are stored as the file gives them; the voxelizer
//   applies the mode per point to the whole product factor × texture × COLOR_0, which is what
//   glTF does per fragment:
//   - BLEND → Keep: the product's A as it is.
//   - OPAQUE (the default) → Opaque: glTF ignores alpha, so A = 1 (a texture's alpha too).
//   - MASK → Mask: where glTF would draw the surface (A >= alphaCutoff) it prints opaque
//     (A = 1); below the cutoff glTF draws nothing, and we keep the product's A (so a cut-out
//     prints as translucent as the file says, rather than vanishing or turning opaque).
//
// Files
// -----
// * External URIs (buffers and images) resolve relative to the .gltf's folder; %XX escapes are
//   decoded. data: URIs are read for buffers and images.
// * Images are never decoded here (TextureSampler reads them with OpenImageIO). An image stored
//   inside the file (a .glb bufferView or a data: URI) is written once to
//   <temp>/metamer-gltf-<pid>/<content hash>.<ext> (ext from the bytes' signature, else the
//   mimeType), so TextureRef::path is a real file; the folder is removed when the process exits
//   normally. Only base colour images are written.
// * A base colour image that is missing (or a texture whose image is only in an extension such as
//   KHR_texture_basisu) is an InputError, unless MeshReadOptions::missingTextureColor is set:
//   then the texture is dropped and that RGBA multiplies the material's factor.
// * Broken files (truncated or garbage .glb, invalid JSON, missing .bin, an accessor, bufferView or
//   index out of range, NaN positions, a node cycle) are InputErrors naming the file; tinygltf's
//   own message is included where it has one. Draco/meshopt-compressed geometry is refused.
#include "GltfAccessors.h"
#include "TinyGltf.h"

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Log.h>
#include <metamer/io/MeshReader.h>

#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <utility>

namespace metamer {
namespace {

namespace fs = std::filesystem;
using gltf::AccessorValues;
using gltf::Normalize;

// ---------------------------------------------------------------------------------------------
// Small conversions

/// The sRGB transfer function (IEC 61966-2-1) of a linear value, clamped to 0..1.
float linearToSrgb(double linear) {
    const double c = std::clamp(linear, 0.0, 1.0);
    return float(c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1.0 / 2.4) - 0.055);
}

/// RFC 3986 percent-decoding ("my%20texture.png" → "my texture.png"); '+' stays '+'.
std::string percentDecode(const std::string& uri) {
    auto hex = [](char c) -> int {
        if (c >= '0' && c <= '9') return c - '0';
        if (c >= 'a' && c <= 'f') return c - 'a' + 10;
        if (c >= 'A' && c <= 'F') return c - 'A' + 10;
        return -1;
    };
    std::string out;
    for (size_t i = 0; i < uri.size(); ++i) {
        if (uri[i] == '%' && i + 2 < uri.size() && hex(uri[i + 1]) >= 0 && hex(uri[i + 2]) >= 0) {
            out += char(hex(uri[i + 1]) * 16 + hex(uri[i + 2]));
            i += 2;
        } else {
            out += uri[i];
        }
    }
    return out;
}

TextureWrap toWrap(int glWrap) {
    switch (glWrap) {
    case TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE:
        return TextureWrap::ClampToEdge;
    case TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT:
        return TextureWrap::MirroredRepeat;
    default:
        return TextureWrap::Repeat;
    }
}

bool startsWith(const std::vector<unsigned char>& bytes, const char* signature, size_t n) {
    return bytes.size() >= n && std::memcmp(bytes.data(), signature, n) == 0;
}

/// The file extension for encoded image bytes: their signature first (OpenImageIO picks its
/// reader by extension), else the declared mimeType.
std::string imageExtension(const std::vector<unsigned char>& bytes, const std::string& mimeType) {
    if (startsWith(bytes, "\x89PNG\r\n\x1a\n", 8)) return ".png";
    if (startsWith(bytes, "\xff\xd8\xff", 3)) return ".jpg";
    if (bytes.size() >= 12 && std::memcmp(bytes.data(), "RIFF", 4) == 0 &&
        std::memcmp(bytes.data() + 8, "WEBP", 4) == 0)
        return ".webp";
    if (startsWith(bytes, "GIF8", 4)) return ".gif";
    if (startsWith(bytes, "BM", 2)) return ".bmp";
    if (startsWith(bytes, "\xabKTX 20\xbb", 8)) return ".ktx2";
    if (mimeType == "image/png") return ".png";
    if (mimeType == "image/jpeg") return ".jpg";
    if (mimeType == "image/webp") return ".webp";
    if (mimeType == "image/ktx2") return ".ktx2";
    return ".img";
}

// ---------------------------------------------------------------------------------------------
// Embedded images written to a per-process cache folder

class EmbeddedImageCache {
public:
    static EmbeddedImageCache& instance() {
        static EmbeddedImageCache sCache;
        return sCache;
    }

    ~EmbeddedImageCache() {
        std::error_code ec;
        if (!mDir.empty()) fs::remove_all(mDir, ec);
    }

    /// Writes the bytes (once per content) and returns the file's path.
    std::string store(const std::vector<unsigned char>& bytes, const std::string& mimeType,
                      const std::string& where) {
        std::lock_guard<std::mutex> lock(mMutex);
        std::error_code ec;
        if (mDir.empty()) {
            const fs::path dir =
                fs::temp_directory_path(ec) / ("metamer-gltf-" + std::to_string(long(::getpid())));
            if (ec || (fs::create_directories(dir, ec), ec))
                throw InputError(where + "cannot create the folder for embedded textures " +
                                 dir.string() + ": " + ec.message());
            mDir = dir;
        }
        uint64_t hash = 0xcbf29ce484222325ull; // FNV-1a 64
        for (const unsigned char b : bytes)
            hash = (hash ^ b) * 0x100000001b3ull;
        char name[40];
        std::snprintf(name, sizeof(name), "%016llx-%zu", static_cast<unsigned long long>(hash),
                      bytes.size());
        const fs::path path = mDir / (std::string(name) + imageExtension(bytes, mimeType));
        if (fs::exists(path, ec) && fs::file_size(path, ec) == bytes.size()) return path.string();
        AtomicOutput out(path.string());
        {
            std::ofstream file(out.tempPath(), std::ios::binary);
            file.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
            if (!file) throw InputError(where + "cannot write embedded texture " + path.string());
        }
        out.commit();
        return path.string();
    }

private:
    EmbeddedImageCache() = default;
    std::mutex mMutex;
    fs::path mDir;
};

// ---------------------------------------------------------------------------------------------
// Loading the file

/// tinygltf's image callback: never decodes. Images from data: URIs keep their encoded bytes;
/// bufferView images are read later with bounds checks (tinygltf hands over a range it has not
/// checked); external images never reach here (TINYGLTF_NO_EXTERNAL_IMAGE keeps their URI).
bool keepEncodedImage(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                      const unsigned char* bytes, int size, void*) {
    if (image->bufferView < 0 && bytes != nullptr && size > 0)
        image->image.assign(bytes, bytes + size);
    image->as_is = true;
    return true;
}

uint32_t readU32(const std::vector<unsigned char>& bytes, size_t at) {
    uint32_t v;
    std::memcpy(&v, bytes.data() + at, 4);
    return v;
}

/// Checks the GLB container (header, chunk lengths) before tinygltf sees it: clearer messages,
/// and tinygltf's own check lets a BIN chunk overrun the declared length by its 8-byte header.
/// Returns the declared length.
size_t checkGlbLayout(const std::vector<unsigned char>& bytes, const std::string& where) {
    const size_t size = bytes.size();
    if (size < 20)
        throw InputError(where + "truncated binary glTF: " + std::to_string(size) +
                         " bytes, less than the 12-byte header and one chunk header");
    const uint32_t version = readU32(bytes, 4);
    const uint32_t length = readU32(bytes, 8);
    if (version != 2)
        throw InputError(where + "binary glTF version " + std::to_string(version) +
                         "; Metamer reads glTF 2.0");
    if (length > size)
        throw InputError(where + "truncated binary glTF: the header says " +
                         std::to_string(length) + " bytes, the file has " + std::to_string(size));
    size_t at = 12;
    for (int chunk = 0; at < length; ++chunk) {
        if (length - at < 8)
            throw InputError(where + "binary glTF chunk " + std::to_string(chunk) +
                             " has a truncated header at byte " + std::to_string(at));
        const uint32_t chunkLength = readU32(bytes, at);
        const uint32_t chunkType = readU32(bytes, at + 4);
        if (chunk == 0 && chunkType != 0x4E4F534Au) // "JSON"
            throw InputError(where + "binary glTF does not start with a JSON chunk");
        if (chunkLength > length - at - 8)
            throw InputError(where + "truncated binary glTF: chunk " + std::to_string(chunk) +
                             " claims " + std::to_string(chunkLength) + " bytes at byte " +
                             std::to_string(at + 8) + ", past the end at " +
                             std::to_string(length));
        at += 8 + size_t(chunkLength);
    }
    return length;
}

std::string trimmed(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == ' '))
        s.pop_back();
    std::replace(s.begin(), s.end(), '\n', ';');
    return s;
}

tinygltf::Model loadModel(const std::string& path, const std::string& where) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(where + "cannot open the file");
    std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)),
                                     std::istreambuf_iterator<char>());
    if (in.bad()) throw InputError(where + "cannot read the file");
    if (bytes.size() >= std::numeric_limits<uint32_t>::max())
        throw InputError(where + "glTF files of 4 GiB or more are not supported");

    tinygltf::TinyGLTF loader;
    loader.SetImageLoader(&keepEncodedImage, nullptr);
    tinygltf::Model model;
    std::string err, warn;
    const std::string baseDir = fs::path(path).parent_path().string();
    bool ok;
    if (startsWith(bytes, "glTF", 4)) {
        const size_t length = checkGlbLayout(bytes, where);
        ok = loader.LoadBinaryFromMemory(&model, &err, &warn, bytes.data(),
                                         static_cast<unsigned int>(length), baseDir);
    } else {
        std::string ext = fs::path(path).extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(),
                       [](unsigned char c) { return char(std::tolower(c)); });
        if (ext == ".glb")
            throw InputError(where + "not a binary glTF file (it does not start with 'glTF')");
        ok = loader.LoadASCIIFromString(&model, &err, &warn,
                                        reinterpret_cast<const char*>(bytes.data()),
                                        static_cast<unsigned int>(bytes.size()), baseDir);
    }
    if (!ok)
        throw InputError(where + "not a valid glTF 2.0 file: " +
                         (err.empty() ? std::string("tinygltf gave no reason") : trimmed(err)));
    if (!warn.empty()) logWarning(where + trimmed(warn));
    return model;
}

// ---------------------------------------------------------------------------------------------
// Materials and textures, resolved once per file

struct ResolvedMaterial {
    Material material; ///< sRGB factor, A as given, alpha mode; texture = file texture or -1
    int texCoord = 0;
};

/// glTF material (or -1 = default) and whether the primitive samples the texture: one part
/// material each.
using MaterialKey = std::pair<int, bool>;

class SceneResources {
public:
    SceneResources(const tinygltf::Model& model, const std::string& where, const fs::path& baseDir,
                   const MeshReadOptions& options)
        : mModel(model), mWhere(where), mBaseDir(baseDir), mOptions(options) {
        mTextures.resize(model.textures.size());
        for (size_t i = 0; i < model.materials.size(); ++i)
            mMaterials.push_back(resolveMaterial(int(i)));
        mDefault.material.name = "default";
        mDefault.material.alphaMode = Material::AlphaMode::Opaque; // glTF's default material
    }

    /// The resolved glTF material, or the default one for -1.
    const ResolvedMaterial& material(int index) const {
        return index < 0 ? mDefault : mMaterials[size_t(index)];
    }
    bool validMaterial(int index) const { return index >= -1 && index < int(mMaterials.size()); }
    const TextureRef& texture(int index) const { return *mTextures[size_t(index)]; }

private:
    ResolvedMaterial resolveMaterial(int index) {
        const tinygltf::Material& m = mModel.materials[size_t(index)];
        ResolvedMaterial r;
        r.material.name = m.name.empty() ? "material " + std::to_string(index) : m.name;
        const std::string what = "material '" + r.material.name + "'";
        const auto& f = m.pbrMetallicRoughness.baseColorFactor;
        glm::vec4 factor(1.0f);
        if (f.size() == 4)
            factor = glm::vec4(linearToSrgb(f[0]), linearToSrgb(f[1]), linearToSrgb(f[2]),
                               float(std::clamp(f[3], 0.0, 1.0)));
        else if (!f.empty())
            throw InputError(mWhere + what + " has a baseColorFactor of " +
                             std::to_string(f.size()) + " numbers, not 4");
        if (m.alphaMode == "BLEND")
            r.material.alphaMode = Material::AlphaMode::Keep;
        else if (m.alphaMode == "MASK")
            r.material.alphaMode = Material::AlphaMode::Mask;
        else if (m.alphaMode == "OPAQUE" || m.alphaMode.empty())
            r.material.alphaMode = Material::AlphaMode::Opaque;
        else
            throw InputError(mWhere + what + " has alphaMode '" + m.alphaMode +
                             "' (glTF has OPAQUE, MASK and BLEND)");
        r.material.alphaCutoff = float(m.alphaCutoff);
        if (m.extensions.count("KHR_materials_pbrSpecularGlossiness"))
            logWarning(mWhere + what +
                       " uses KHR_materials_pbrSpecularGlossiness; its "
                       "diffuse colour is ignored and baseColor is used");

        const tinygltf::TextureInfo& info = m.pbrMetallicRoughness.baseColorTexture;
        if (info.index >= 0) {
            if (info.extensions.count("KHR_texture_transform"))
                logWarning(mWhere + what + " uses KHR_texture_transform, which is ignored");
            std::string problem;
            if (resolveTexture(info.index, what, &problem)) {
                r.material.texture = info.index;
                r.texCoord = info.texCoord;
            } else if (mOptions.missingTextureColor) {
                logWarning(mWhere + what + ": " + problem + "; using the missing-texture colour");
                factor *= *mOptions.missingTextureColor;
            } else {
                throw InputError(mWhere + what + ": " + problem);
            }
        }
        r.material.baseColor = factor;
        return r;
    }

    /// Fills mTextures[index]; returns false with a reason if the image is missing.
    bool resolveTexture(int index, const std::string& what, std::string* problem) {
        if (index >= int(mModel.textures.size()))
            throw InputError(mWhere + what + " refers to texture " + std::to_string(index) +
                             ", but the file has " + std::to_string(mModel.textures.size()));
        if (mTextures[size_t(index)]) return true;
        const tinygltf::Texture& tex = mModel.textures[size_t(index)];
        if (tex.source < 0) {
            std::string ext;
            for (const auto& kv : tex.extensions)
                ext += (ext.empty() ? "" : ", ") + kv.first;
            *problem = "texture " + std::to_string(index) + " has no image Metamer can read" +
                       (ext.empty() ? "" : " (its image is only in " + ext + ")");
            return false;
        }
        if (size_t(tex.source) >= mModel.images.size())
            throw InputError(mWhere + "texture " + std::to_string(index) + " refers to image " +
                             std::to_string(tex.source) + ", but the file has " +
                             std::to_string(mModel.images.size()));
        const tinygltf::Image& image = mModel.images[size_t(tex.source)];
        TextureRef ref;
        const std::string imageName = "image " + std::to_string(tex.source);
        if (image.bufferView >= 0) {
            size_t length = 0;
            const unsigned char* bytes =
                gltf::bufferViewBytes(mModel, image.bufferView, mWhere, imageName, &length);
            ref.path = EmbeddedImageCache::instance().store(
                std::vector<unsigned char>(bytes, bytes + length), image.mimeType, mWhere);
        } else if (!image.uri.empty()) {
            const fs::path file = (mBaseDir / percentDecode(image.uri)).lexically_normal();
            std::error_code ec;
            if (!fs::is_regular_file(file, ec)) {
                *problem =
                    "texture '" + image.uri + "' does not exist (looked for " + file.string() + ")";
                return false;
            }
            ref.path = file.string();
        } else if (!image.image.empty()) {
            ref.path = EmbeddedImageCache::instance().store(image.image, image.mimeType, mWhere);
        } else {
            *problem = imageName + " has no data";
            return false;
        }
        if (tex.sampler >= 0) {
            if (size_t(tex.sampler) >= mModel.samplers.size())
                throw InputError(mWhere + "texture " + std::to_string(index) +
                                 " refers to sampler " + std::to_string(tex.sampler) +
                                 ", but the file has " + std::to_string(mModel.samplers.size()));
            ref.wrapS = toWrap(mModel.samplers[size_t(tex.sampler)].wrapS);
            ref.wrapT = toWrap(mModel.samplers[size_t(tex.sampler)].wrapT);
        }
        ref.flipV = true; // glTF: uv (0,0) is the top-left corner of the image
        mTextures[size_t(index)] = ref;
        return true;
    }

    const tinygltf::Model& mModel;
    std::string mWhere;
    fs::path mBaseDir;
    const MeshReadOptions& mOptions;
    std::vector<ResolvedMaterial> mMaterials;
    ResolvedMaterial mDefault;
    std::vector<std::optional<TextureRef>> mTextures;
};

// ---------------------------------------------------------------------------------------------
// Meshes, decoded once per glTF mesh in the mesh's own coordinates

struct DecodedPrimitive {
    std::vector<glm::dvec3> positions;
    std::vector<glm::vec4> colors;     ///< sRGB RGB, A as given; empty if none
    std::vector<glm::uvec3> triangles; ///< into positions, as the file winds them
    std::vector<glm::vec2> cornerUv;   ///< 3 per triangle when the texture is sampled
    MaterialKey material{-1, false};
};

struct DecodedMesh {
    std::vector<DecodedPrimitive> primitives;
};

std::string meshLabel(const tinygltf::Model& model, int mesh) {
    const std::string& name = model.meshes[size_t(mesh)].name;
    return name.empty() ? "mesh " + std::to_string(mesh) : "mesh '" + name + "'";
}

/// Triangles from an index list by glTF primitive mode (the glTF 2.0 topology table).
std::vector<glm::uvec3> assembleTriangles(const std::vector<uint32_t>& idx, int mode,
                                          const std::string& where, const std::string& what) {
    std::vector<glm::uvec3> tris;
    const size_t n = idx.size();
    auto degenerate = [](uint32_t a, uint32_t b, uint32_t c) { return a == b || b == c || a == c; };
    if (mode == TINYGLTF_MODE_TRIANGLES) {
        if (n % 3 != 0)
            throw InputError(where + what + " has " + std::to_string(n) +
                             " vertices (indices), not a multiple of 3 for TRIANGLES");
        tris.reserve(n / 3);
        for (size_t i = 0; i < n; i += 3)
            tris.emplace_back(idx[i], idx[i + 1], idx[i + 2]);
    } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
        // p_i = {v_i, v_{i+1+i%2}, v_{i+2-i%2}}: every triangle keeps the first one's winding.
        for (size_t i = 0; i + 2 < n; ++i) {
            const uint32_t a = idx[i], b = idx[i + 1 + i % 2], c = idx[i + 2 - i % 2];
            if (!degenerate(a, b, c)) tris.emplace_back(a, b, c);
        }
    } else if (mode == TINYGLTF_MODE_TRIANGLE_FAN) {
        // p_i = {v_{i+1}, v_{i+2}, v_0}
        for (size_t i = 0; i + 2 < n; ++i) {
            const uint32_t a = idx[i + 1], b = idx[i + 2], c = idx[0];
            if (!degenerate(a, b, c)) tris.emplace_back(a, b, c);
        }
    }
    return tris;
}

class MeshDecoder {
public:
    MeshDecoder(const tinygltf::Model& model, const SceneResources& resources,
                const std::string& where)
        : mModel(model), mResources(resources), mWhere(where) {}

    const DecodedMesh& mesh(int index) {
        auto it = mDecoded.find(index);
        if (it == mDecoded.end()) it = mDecoded.emplace(index, decode(index)).first;
        return it->second;
    }

private:
    DecodedMesh decode(int meshIndex) {
        DecodedMesh out;
        const tinygltf::Mesh& mesh = mModel.meshes[size_t(meshIndex)];
        for (size_t p = 0; p < mesh.primitives.size(); ++p) {
            const std::string what =
                meshLabel(mModel, meshIndex) + " primitive " + std::to_string(p);
            DecodedPrimitive prim;
            if (decodePrimitive(mesh.primitives[p], what, &prim))
                out.primitives.push_back(std::move(prim));
        }
        return out;
    }

    bool decodePrimitive(const tinygltf::Primitive& src, const std::string& what,
                         DecodedPrimitive* out) {
        if (src.extensions.count("KHR_draco_mesh_compression"))
            throw InputError(mWhere + what +
                             " is Draco-compressed, which Metamer cannot read; "
                             "decompress it first (e.g. gltf-transform copy)");
        const int mode = src.mode < 0 ? TINYGLTF_MODE_TRIANGLES : src.mode;
        if (mode == TINYGLTF_MODE_POINTS || mode == TINYGLTF_MODE_LINE ||
            mode == TINYGLTF_MODE_LINE_LOOP || mode == TINYGLTF_MODE_LINE_STRIP) {
            logWarning(mWhere + what +
                       " is made of points or lines, which cannot be printed; "
                       "skipped");
            return false;
        }
        if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
            mode != TINYGLTF_MODE_TRIANGLE_FAN)
            throw InputError(mWhere + what + " has primitive mode " + std::to_string(mode) +
                             " (glTF has 0..6)");
        const auto position = src.attributes.find("POSITION");
        if (position == src.attributes.end()) {
            logWarning(mWhere + what + " has no POSITION attribute; skipped");
            return false;
        }
        if (!src.targets.empty())
            logWarning(mWhere + what + " has morph targets, which are ignored");
        if (!mResources.validMaterial(src.material))
            throw InputError(mWhere + what + " refers to material " + std::to_string(src.material) +
                             ", which does not exist");

        // Positions
        expectType(position->second, what + " POSITION", {TINYGLTF_TYPE_VEC3});
        const AccessorValues pos = gltf::readAccessor(mModel, position->second, mWhere,
                                                      what + " POSITION", Normalize::AsDeclared);
        const size_t nv = pos.count;
        if (nv > size_t(std::numeric_limits<uint32_t>::max()))
            throw InputError(mWhere + what + " has more than 2^32 vertices");
        out->positions.resize(nv);
        for (size_t i = 0; i < nv; ++i) {
            const glm::dvec3 p(pos.at(i, 0), pos.at(i, 1), pos.at(i, 2));
            if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
                throw InputError(mWhere + what + ": POSITION of vertex " + std::to_string(i) +
                                 " is NaN or infinite");
            out->positions[i] = p;
        }

        // Indices → triangles
        std::vector<uint32_t> indices;
        if (src.indices >= 0) {
            const tinygltf::Accessor& acc =
                gltf::accessorAt(mModel, src.indices, mWhere, what + " indices");
            if (acc.type != TINYGLTF_TYPE_SCALAR ||
                (acc.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
                 acc.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
                 acc.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) ||
                acc.normalized)
                throw InputError(mWhere + what + " indices (accessor " +
                                 std::to_string(src.indices) + ") are " +
                                 gltf::accessorTypeName(acc.type) + " of " +
                                 gltf::componentTypeName(acc.componentType) +
                                 (acc.normalized ? ", normalized" : "") +
                                 "; glTF requires SCALAR unsigned byte, short or int");
            const AccessorValues idx = gltf::readAccessor(mModel, src.indices, mWhere,
                                                          what + " indices", Normalize::AsDeclared);
            indices.resize(idx.count);
            for (size_t i = 0; i < idx.count; ++i) {
                const double v = idx.values[i];
                if (v >= double(nv))
                    throw InputError(mWhere + what + ": index " + std::to_string(i) +
                                     " refers to vertex " + std::to_string(uint64_t(v)) +
                                     ", but the primitive has " + std::to_string(nv));
                indices[i] = uint32_t(v);
            }
        } else {
            indices.resize(nv);
            for (size_t i = 0; i < nv; ++i)
                indices[i] = uint32_t(i);
        }
        out->triangles = assembleTriangles(indices, mode, mWhere, what);

        // Material variant: is the texture sampled here?
        const ResolvedMaterial& material = mResources.material(src.material);
        bool textured = false;
        if (material.material.texture >= 0) {
            const std::string set = "TEXCOORD_" + std::to_string(material.texCoord);
            const auto uv = src.attributes.find(set);
            if (uv == src.attributes.end()) {
                logWarning(mWhere + what + ": material '" + material.material.name +
                           "' has a texture on " + set +
                           ", which the primitive lacks; the "
                           "texture is not used here");
            } else {
                textured = true;
                readCornerUv(uv->second, what + " " + set, nv, out);
            }
        }

        // Vertex colours (the material's alpha mode acts on them later, per point)
        const auto color = src.attributes.find("COLOR_0");
        if (color != src.attributes.end()) readColors(color->second, what + " COLOR_0", nv, out);
        out->material = MaterialKey(src.material, textured);
        return true;
    }

    void expectType(int accessor, const std::string& what, std::initializer_list<int> types) {
        const tinygltf::Accessor& acc = gltf::accessorAt(mModel, accessor, mWhere, what);
        if (std::find(types.begin(), types.end(), acc.type) == types.end()) {
            std::string list;
            for (const int t : types)
                list += (list.empty() ? "" : " or ") + gltf::accessorTypeName(t);
            throw InputError(mWhere + what + " (accessor " + std::to_string(accessor) + ") is " +
                             gltf::accessorTypeName(acc.type) + ", not " + list);
        }
    }

    void expectCount(const AccessorValues& values, size_t nv, const std::string& what) {
        if (values.count != nv)
            throw InputError(mWhere + what + " has " + std::to_string(values.count) +
                             " elements, but POSITION has " + std::to_string(nv));
    }

    void readColors(int accessor, const std::string& what, size_t nv, DecodedPrimitive* out) {
        expectType(accessor, what, {TINYGLTF_TYPE_VEC3, TINYGLTF_TYPE_VEC4});
        const int ct = mModel.accessors[size_t(accessor)].componentType;
        if (ct != TINYGLTF_COMPONENT_TYPE_FLOAT && ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
            ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT)
            throw InputError(mWhere + what + " is " + gltf::componentTypeName(ct) +
                             "; glTF allows float, unsigned byte or unsigned short");
        const AccessorValues c =
            gltf::readAccessor(mModel, accessor, mWhere, what, Normalize::Always);
        expectCount(c, nv, what);
        out->colors.resize(nv);
        for (size_t i = 0; i < nv; ++i) {
            const double a = c.components == 4 ? c.at(i, 3) : 1.0;
            if (!std::isfinite(c.at(i, 0)) || !std::isfinite(c.at(i, 1)) ||
                !std::isfinite(c.at(i, 2)) || !std::isfinite(a))
                throw InputError(mWhere + what + " of vertex " + std::to_string(i) +
                                 " is NaN or infinite");
            out->colors[i] = glm::vec4(linearToSrgb(c.at(i, 0)), linearToSrgb(c.at(i, 1)),
                                       linearToSrgb(c.at(i, 2)), float(std::clamp(a, 0.0, 1.0)));
        }
    }

    void readCornerUv(int accessor, const std::string& what, size_t nv, DecodedPrimitive* out) {
        expectType(accessor, what, {TINYGLTF_TYPE_VEC2});
        const AccessorValues uv =
            gltf::readAccessor(mModel, accessor, mWhere, what, Normalize::AsDeclared);
        expectCount(uv, nv, what);
        out->cornerUv.reserve(3 * out->triangles.size());
        for (const auto& t : out->triangles)
            for (int k = 0; k < 3; ++k) {
                const glm::vec2 v(float(uv.at(t[k], 0)), float(uv.at(t[k], 1)));
                if (!std::isfinite(v.x) || !std::isfinite(v.y))
                    throw InputError(mWhere + what + " of vertex " + std::to_string(t[k]) +
                                     " is NaN or infinite");
                out->cornerUv.push_back(v);
            }
    }

    const tinygltf::Model& mModel;
    const SceneResources& mResources;
    std::string mWhere;
    std::map<int, DecodedMesh> mDecoded;
};

// ---------------------------------------------------------------------------------------------
// The node tree

struct MeshInstance {
    int node;
    int mesh;
    glm::dmat4 world;
};

glm::dmat4 localTransform(const tinygltf::Node& node, int index, const std::string& where) {
    const std::string what = "node " + std::to_string(index);
    auto finite = [](const std::vector<double>& v) {
        return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
    };
    if (!finite(node.matrix) || !finite(node.translation) || !finite(node.rotation) ||
        !finite(node.scale))
        throw InputError(where + what + " has a NaN or infinite transform");
    if (!node.matrix.empty()) {
        if (node.matrix.size() != 16)
            throw InputError(where + what + " has a matrix of " +
                             std::to_string(node.matrix.size()) + " numbers, not 16");
        return glm::make_mat4(node.matrix.data()); // both column-major
    }
    glm::dmat4 m(1.0);
    if (!node.translation.empty()) {
        if (node.translation.size() != 3)
            throw InputError(where + what + " has a translation of " +
                             std::to_string(node.translation.size()) + " numbers, not 3");
        m[3] = glm::dvec4(node.translation[0], node.translation[1], node.translation[2], 1.0);
    }
    if (!node.rotation.empty()) {
        if (node.rotation.size() != 4)
            throw InputError(where + what + " has a rotation of " +
                             std::to_string(node.rotation.size()) + " numbers, not 4");
        // glTF stores (x, y, z, w); glm's constructor takes (w, x, y, z).
        glm::dquat q(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
        const double len = glm::length(q);
        if (!(len > 0.0)) throw InputError(where + what + " has a zero rotation quaternion");
        m = m * glm::mat4_cast(q / len);
    }
    if (!node.scale.empty()) {
        if (node.scale.size() != 3)
            throw InputError(where + what + " has a scale of " + std::to_string(node.scale.size()) +
                             " numbers, not 3");
        m = m * glm::dmat4(glm::dvec4(node.scale[0], 0, 0, 0), glm::dvec4(0, node.scale[1], 0, 0),
                           glm::dvec4(0, 0, node.scale[2], 0), glm::dvec4(0, 0, 0, 1));
    }
    return m;
}

class SceneWalker {
public:
    SceneWalker(const tinygltf::Model& model, const std::string& where)
        : mModel(model), mWhere(where), mOnPath(model.nodes.size(), false) {}

    std::vector<MeshInstance> walk() {
        for (const int root : roots())
            visit(root, glm::dmat4(1.0), "scene");
        return std::move(mInstances);
    }

private:
    std::vector<int> roots() const {
        const int nScenes = int(mModel.scenes.size());
        if (mModel.defaultScene >= nScenes)
            throw InputError(mWhere + "the default scene is " +
                             std::to_string(mModel.defaultScene) + ", but the file has " +
                             std::to_string(nScenes));
        if (nScenes > 0) return mModel.scenes[size_t(std::max(mModel.defaultScene, 0))].nodes;
        // No scenes: every node that is nobody's child.
        std::vector<bool> isChild(mModel.nodes.size(), false);
        for (const auto& n : mModel.nodes)
            for (const int c : n.children)
                if (c >= 0 && size_t(c) < isChild.size()) isChild[size_t(c)] = true;
        std::vector<int> out;
        for (size_t i = 0; i < isChild.size(); ++i)
            if (!isChild[i]) out.push_back(int(i));
        return out;
    }

    void visit(int index, const glm::dmat4& parent, const std::string& from) {
        if (index < 0 || size_t(index) >= mModel.nodes.size())
            throw InputError(mWhere + from + " refers to node " + std::to_string(index) +
                             ", but the file has " + std::to_string(mModel.nodes.size()));
        if (mOnPath[size_t(index)])
            throw InputError(mWhere + "the node hierarchy has a cycle through node " +
                             std::to_string(index));
        const tinygltf::Node& node = mModel.nodes[size_t(index)];
        const glm::dmat4 world = parent * localTransform(node, index, mWhere);
        if (node.mesh >= 0) {
            if (size_t(node.mesh) >= mModel.meshes.size())
                throw InputError(mWhere + "node " + std::to_string(index) + " refers to mesh " +
                                 std::to_string(node.mesh) + ", but the file has " +
                                 std::to_string(mModel.meshes.size()));
            if (node.skin >= 0)
                logWarning(mWhere + "node " + std::to_string(index) +
                           " is skinned; skinning is ignored (the mesh is placed by the node)");
            mInstances.push_back({index, node.mesh, world});
        }
        mOnPath[size_t(index)] = true;
        for (const int child : node.children)
            visit(child, world, "node " + std::to_string(index));
        mOnPath[size_t(index)] = false;
    }

    const tinygltf::Model& mModel;
    std::string mWhere;
    std::vector<bool> mOnPath;
    std::vector<MeshInstance> mInstances;
};

// ---------------------------------------------------------------------------------------------
// Parts

class PartBuilder {
public:
    PartBuilder(std::string name, const std::string& sourceFile, const SceneResources& resources)
        : mResources(resources) {
        mPart.name = std::move(name);
        mPart.sourceFile = sourceFile;
    }

    void add(const DecodedMesh& mesh, const glm::dmat4& world, const std::string& where) {
        const bool mirrored = glm::determinant(glm::dmat3(world)) < 0.0;
        for (const DecodedPrimitive& prim : mesh.primitives) {
            const size_t base = mPart.positions.size();
            if (base + prim.positions.size() > size_t(std::numeric_limits<uint32_t>::max()))
                throw InputError(where + "part '" + mPart.name + "' has more than 2^32 vertices");
            // An attribute appears when the first primitive has it; earlier ones get neutral
            // values (white, uv 0 on faces whose material has no texture anyway).
            if (!prim.colors.empty() && !mHasColors) {
                mPart.vertexColors.assign(base, glm::vec4(1.0f));
                mHasColors = true;
            }
            if (!prim.cornerUv.empty() && !mHasUv) {
                mPart.cornerTexcoords.assign(3 * mPart.triangles.size(), glm::vec2(0.0f));
                mHasUv = true;
            }

            for (const glm::dvec3& p : prim.positions)
                mPart.positions.push_back(glm::dvec3(world * glm::dvec4(p, 1.0)));
            if (mHasColors) {
                if (prim.colors.empty())
                    mPart.vertexColors.insert(mPart.vertexColors.end(), prim.positions.size(),
                                              glm::vec4(1.0f));
                else
                    mPart.vertexColors.insert(mPart.vertexColors.end(), prim.colors.begin(),
                                              prim.colors.end());
            }
            const int slot = materialSlot(prim.material);
            for (size_t f = 0; f < prim.triangles.size(); ++f) {
                glm::uvec3 t = prim.triangles[f] + glm::uvec3(uint32_t(base));
                if (mirrored) std::swap(t[1], t[2]);
                mPart.triangles.push_back(t);
                mPart.faceMaterial.push_back(slot);
                if (!mHasUv) continue;
                glm::vec2 uv[3] = {glm::vec2(0.0f), glm::vec2(0.0f), glm::vec2(0.0f)};
                if (!prim.cornerUv.empty())
                    for (int k = 0; k < 3; ++k)
                        uv[k] = prim.cornerUv[3 * f + size_t(k)];
                if (mirrored) std::swap(uv[1], uv[2]);
                mPart.cornerTexcoords.insert(mPart.cornerTexcoords.end(), uv, uv + 3);
            }
        }
    }

    bool empty() const { return mPart.triangles.empty(); }
    MeshPart take() { return std::move(mPart); }

private:
    int materialSlot(const MaterialKey& key) {
        const auto it = mSlots.find(key);
        if (it != mSlots.end()) return it->second;
        const auto [index, textured] = key;
        const ResolvedMaterial& r = mResources.material(index);
        Material m = r.material;
        m.texture = textured ? textureSlot(r.material.texture) : -1;
        const int slot = int(mPart.materials.size());
        mPart.materials.push_back(m);
        mSlots.emplace(key, slot);
        return slot;
    }

    int textureSlot(int fileTexture) {
        const auto it = mTextureSlots.find(fileTexture);
        if (it != mTextureSlots.end()) return it->second;
        const int slot = int(mPart.textures.size());
        mPart.textures.push_back(mResources.texture(fileTexture));
        mTextureSlots.emplace(fileTexture, slot);
        return slot;
    }

    const SceneResources& mResources;
    MeshPart mPart;
    bool mHasColors = false, mHasUv = false;
    std::map<MaterialKey, int> mSlots;
    std::map<int, int> mTextureSlots;
};

// ---------------------------------------------------------------------------------------------

class GltfReader final : public MeshReader {
public:
    std::vector<std::string> extensions() const override { return {"gltf", "glb"}; }

    std::vector<MeshPart> read(const std::string& path,
                               const MeshReadOptions& options) const override {
        const std::string where = "read mesh: " + path + ": ";
        const tinygltf::Model model = loadModel(path, where);
        checkExtensions(model, where);

        const SceneResources resources(model, where, fs::path(path).parent_path(), options);
        MeshDecoder decoder(model, resources, where);
        const std::vector<MeshInstance> instances = SceneWalker(model, where).walk();

        std::vector<MeshPart> parts;
        if (options.splitParts) {
            for (const MeshInstance& inst : instances) {
                const std::string& nodeName = model.nodes[size_t(inst.node)].name;
                const std::string& meshName = model.meshes[size_t(inst.mesh)].name;
                const std::string name = !nodeName.empty()   ? nodeName
                                         : !meshName.empty() ? meshName
                                                             : "node " + std::to_string(inst.node);
                PartBuilder builder(name, path, resources);
                builder.add(decoder.mesh(inst.mesh), inst.world, where);
                if (!builder.empty()) parts.push_back(builder.take());
            }
        } else {
            PartBuilder builder(fs::path(path).stem().string(), path, resources);
            for (const MeshInstance& inst : instances)
                builder.add(decoder.mesh(inst.mesh), inst.world, where);
            if (!builder.empty()) parts.push_back(builder.take());
        }
        if (parts.empty())
            throw InputError(where + "the scene holds no triangles (" +
                             std::to_string(instances.size()) +
                             " mesh instances, none with triangle primitives)");
        for (const MeshPart& part : parts)
            validateMesh(part);
        return parts;
    }

private:
    static void checkExtensions(const tinygltf::Model& model, const std::string& where) {
        for (const std::string& ext : model.extensionsRequired)
            if (ext == "KHR_draco_mesh_compression" || ext == "EXT_meshopt_compression" ||
                ext == "KHR_meshopt_compression")
                throw InputError(where + "requires " + ext +
                                 ", which Metamer cannot read; decompress the file first "
                                 "(e.g. gltf-transform copy)");
        // Extensions that change the colour or shape in ways this reader ignores.
        static const char* const kIgnored[] = {
            "KHR_materials_transmission", "KHR_materials_volume",
            "KHR_texture_transform",      "KHR_materials_pbrSpecularGlossiness",
            "KHR_materials_variants",     "EXT_mesh_gpu_instancing"};
        std::string ignored;
        for (const std::string& ext : model.extensionsUsed)
            if (std::find(std::begin(kIgnored), std::end(kIgnored), ext) != std::end(kIgnored))
                ignored += (ignored.empty() ? "" : ", ") + ext;
        if (!ignored.empty())
            logVerbose(where + "uses " + ignored +
                       "; Metamer reads base colour and alpha only and ignores these");
    }
};

const Registrar<MeshReaderRegistry> sRegister("gltf",
                                              [] { return std::make_unique<GltfReader>(); });

} // namespace
} // namespace metamer
