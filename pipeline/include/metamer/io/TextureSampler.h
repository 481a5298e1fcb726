/// @file TextureSampler.h
/// @brief Bilinear RGBA lookups in mesh textures through OpenImageIO's TextureSystem, which keeps
/// huge textures in bounded memory (tiles cached on demand).
///
/// Alpha is read unassociated (docs/design.md §"Conventions": A is translucency, RGB is never
/// premultiplied). 8/16-bit, palette, grey and grey+alpha images all come back as RGBA 0..1 (grey →
/// R=G=B, no alpha channel → A = 1). Thread-safe: sample() may be called from many threads at once.
#pragma once

#include <metamer/io/Mesh.h>

#include <glm/vec2.hpp>
#include <glm/vec4.hpp>

#include <memory>
#include <string>

namespace metamer {

class TextureSampler {
public:
    /// cacheMegabytes bounds the tile cache.
    explicit TextureSampler(int cacheMegabytes = 256);
    ~TextureSampler();
    TextureSampler(const TextureSampler&) = delete;
    TextureSampler& operator=(const TextureSampler&) = delete;

    /// Opens a texture; returns a handle for sample(). Throws InputError naming the texture
    /// (and the mesh, passed as context) if it is missing or unreadable.
    int open(const TextureRef& texture, const std::string& context);

    /// Bilinear sample at texture coordinate uv (u right, v up unless the ref says flipV),
    /// with the texture's wrap modes.
    glm::vec4 sample(int handle, glm::vec2 uv) const;

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

} // namespace metamer
