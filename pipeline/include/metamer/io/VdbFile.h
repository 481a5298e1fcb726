/// @file VdbFile.h
/// @brief Reading and writing OpenVDB files safely: a pre-scan that bounds what a file may make
/// OpenVDB allocate, and a writer that checks every write.
///
/// OpenVDB's reader trusts the sizes a file declares (string lengths, metadata sizes, node and
/// tile counts, compressed chunk sizes) and does not stop at the end of the stream, so one
/// flipped byte can make it allocate gigabytes before it fails. checkVdbFile walks the same
/// layout first, without allocating by any declared size, and refuses a file whose declared
/// sizes do not fit in it. The format it follows is described in docs/reliability.md.
#pragma once

#include <openvdb/Grid.h>
#include <openvdb/MetaMap.h>

#include <string>

namespace metamer {

/// Checks that every size path declares fits within the file: the header, the file's metadata,
/// every grid descriptor and, for trees of the standard 5-4-3 configuration with value types
/// bool, mask, int32, int64, float, double, vec3i, vec3s or vec3d, each grid's metadata,
/// transform, topology and leaf buffers. Other grid types (points, custom trees) get the checks
/// up to their descriptor and offsets. With forDelayedLoading (a reader that opens the file with
/// delayed loading), every leaf chunk is also decompressed once, in bounded memory: OpenVDB 10
/// crashes on freeing a delay-loaded leaf whose chunk failed to decompress. A file is scanned
/// once per process (by path, size, modification time and forDelayedLoading).
/// @throw InputError "read PATH: damaged or truncated VDB: ..." naming the part that does not
/// fit, or if the file cannot be opened.
void checkVdbFile(const std::string& path, bool forDelayedLoading = false);

/// Writes grids and meta to tempPath (the temporary of an AtomicOutput for finalPath) as
/// openvdb::io::File::write does, byte for byte, but checks the stream after writing, its flush
/// and its close, makes the UUID content-derived (makeVdbUuidDeterministic) and verifies the
/// size on disk.
/// @throw InputError "write FINALPATH: ..." on any failure (a full disk, a failing device).
void writeVdbFile(const std::string& finalPath, const std::string& tempPath,
                  const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& meta);
void writeVdbFile(const std::string& finalPath, const std::string& tempPath,
                  const openvdb::GridPtrVec& grids, const openvdb::MetaMap& meta);

} // namespace metamer
