#pragma once
// Mesh files: OBJ and PLY (ASCII and binary little-endian). Vertex order is
// preserved exactly on read and write; polygons are fan-triangulated on read.
// Readers throw InputError naming the file and the line (OBJ, ASCII PLY) or
// element (binary PLY) at fault; face indices are range-checked.
#include <filesystem>
#include <string>

#include "scanimate/core/mesh.h"

namespace scanimate {

enum class MeshFormat {
  kObj,
  kPlyAscii,
  kPlyBinary,  // little-endian
};

// Reads by extension (.obj, .ply; case-insensitive).
Mesh ReadMesh(const std::filesystem::path& path);
Mesh ReadObj(const std::filesystem::path& path);
Mesh ReadPly(const std::filesystem::path& path);
// Only the faces of the OBJ group `group` (named by an `o` or `g` line), with
// the vertices they reference, compacted in their original relative order.
// Throws InputError listing the file's groups when `group` is not among them.
Mesh ReadObjGroup(const std::filesystem::path& path, const std::string& group);

// Writes atomically: to a temporary file beside `path`, renamed over it once
// complete, so a crash never leaves a half-written file under the final name.
void WriteMesh(const std::filesystem::path& path, const Mesh& mesh, MeshFormat format);
// Chooses the format by extension: .obj, .ply (binary little-endian).
void WriteMesh(const std::filesystem::path& path, const Mesh& mesh);

}  // namespace scanimate
