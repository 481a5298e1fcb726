/// @file JobIdentity.h
/// @brief The identity of a print job: a SHA-256 of everything that decides its bytes — the
/// metamer version, the input files' contents and the settings that change the output — and
/// of nothing else (not the slice range, output name, thread count or file paths). Every part
/// written by `metamer print --slices` records it, so that `metamer merge` can refuse parts of
/// other jobs (docs/shards.md).
#pragma once

#include <metamer/io/Scene.h>
#include <metamer/voxelize/SceneObjects.h>

#include <string>
#include <utility>
#include <vector>

namespace metamer {

/// Lowercase hex SHA-256 over: a format tag and the version; the settings as "name=value"
/// lines, sorted by name (values of one name keep their order); then for each file, in the
/// order given, its size and bytes. Paths are not hashed, so the same files under other
/// names (another host's mount) give the same identity. Throws InputError naming a file that
/// cannot be read.
std::string jobIdentity(const std::vector<std::string>& files,
                        std::vector<std::pair<std::string, std::string>> settings);

/// The files a loaded scene was made from, each once, in a fixed order: the scene file, the
/// mesh files, the material libraries their OBJ files name (mtllib) and the texture images.
std::vector<std::string> jobInputFiles(const Scene& scene, const LoadedScene& loaded);

} // namespace metamer
