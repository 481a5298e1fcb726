/// @file EmbeddedFiles.h
/// @brief Files that readers make for images stored inside a mesh file (3MF package parts,
/// VRML PixelTextures), so that TextureSampler can open them by path like any other texture.
///
/// They live in <temp>/metamer-embedded-<pid>/, named by a hash of their content (the same
/// image is written once), and the folder is removed when the process exits normally.
#pragma once

#include <string>

namespace metamer {
namespace embedded {

/// Writes encoded image bytes and returns the file's path. The extension comes from the bytes'
/// signature (OpenImageIO picks its reader by it), else from contentType (image/png, image/jpeg).
std::string storeImage(const std::string& bytes, const std::string& contentType,
                       const std::string& where);

/// Writes 8-bit pixels (rows top first, `channels` interleaved) as a PNG and returns its path.
std::string storePixels(const unsigned char* pixels, int width, int height, int channels,
                        const std::string& where);

} // namespace embedded
} // namespace metamer
