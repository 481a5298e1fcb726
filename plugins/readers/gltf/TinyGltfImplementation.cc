// The tinygltf implementation, compiled once for the glTF reader (see TinyGltf.h for why it is
// not the Debian shared library). Third-party code: its warnings are not ours to fix.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wall"
#pragma GCC diagnostic ignored "-Wextra"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#define TINYGLTF_IMPLEMENTATION
#include "TinyGltf.h"
#pragma GCC diagnostic pop
