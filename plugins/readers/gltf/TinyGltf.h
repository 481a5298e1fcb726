// The one way this plugin includes tinygltf, so that every translation unit sees the same
// configuration (the class's inline members depend on these macros).
//
// Debian ships tinygltf both as a header and as libtinygltf.so (README.Debian). We compile the
// implementation ourselves (TinyGltfImplementation.cc) instead of linking the library, because
//   * images are never decoded here: TextureSampler reads them later through OpenImageIO, so
//     stb_image is not needed (TINYGLTF_NO_STB_IMAGE*) and external image files are not even
//     read (TINYGLTF_NO_EXTERNAL_IMAGE keeps only their URI), which the prebuilt library cannot
//     be told;
//   * no CMake change is needed: nlohmann/json.hpp is on the default include path.
#pragma once

#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#define TINYGLTF_NO_INCLUDE_STB_IMAGE
#define TINYGLTF_NO_INCLUDE_STB_IMAGE_WRITE

#include <tiny_gltf.h>
