// Mesh files by extension, and what the OBJ (obj_io.cc) and PLY (ply_io.cc)
// code shares.
#include "scanimate/core/mesh_io.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include "file_util.h"
#include "mesh_io_internal.h"
#include "scanimate/core/error.h"
#include "text_tokens.h"

namespace scanimate {

namespace fs = std::filesystem;

namespace internal {

void Fail(const fs::path& path, const std::string& what) {
  throw InputError(path.string() + ": " + what);
}

void FailLine(const fs::path& path, std::size_t line, const std::string& what) {
  Fail(path, "line " + std::to_string(line) + ": " + what);
}

std::string ReadWholeFile(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) Fail(path, "is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail(path, std::string("cannot open: ") + std::strerror(errno));
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) Fail(path, "cannot determine the file size");
  in.seekg(0, std::ios::beg);
  std::string content(static_cast<std::size_t>(size), '\0');
  if (!in.read(content.data(), size)) Fail(path, "read error");
  return content;
}

void AppendFan(const int* polygon, std::size_t count, std::vector<int>* triangles) {
  for (std::size_t i = 1; i + 1 < count; ++i) {
    triangles->push_back(polygon[0]);
    triangles->push_back(polygon[i]);
    triangles->push_back(polygon[i + 1]);
  }
}

Triangles ToTriangles(const std::vector<int>& indices) {
  Triangles F(static_cast<Eigen::Index>(indices.size() / 3), 3);
  std::copy(indices.begin(), indices.end(), F.data());
  return F;
}

void AppendFormatted(std::string* out, const char* format, double x, double y, double z) {
  char buffer[128];
  const int n = std::snprintf(buffer, sizeof(buffer), format, x, y, z);
  out->append(buffer, static_cast<std::size_t>(n));
}

void AppendFormatted(std::string* out, const char* format, long a, long b, long c) {
  char buffer[64];
  const int n = std::snprintf(buffer, sizeof(buffer), format, a, b, c);
  out->append(buffer, static_cast<std::size_t>(n));
}

}  // namespace internal

namespace {

std::string LowercaseExtension(const fs::path& path) {
  std::string extension = path.extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return extension;
}

[[noreturn]] void FailExtension(const fs::path& path) {
  internal::Fail(path, "unknown mesh file extension " + internal::Quote(LowercaseExtension(path)) +
                           " (expected .obj or .ply)");
}

// A bug in the caller, not bad input: meshes are checked where they are made.
void CheckWritable(const Mesh& mesh) {
  if (!mesh.V.allFinite()) throw std::invalid_argument("WriteMesh: non-finite vertex coordinate");
  if (mesh.F.size() > 0 && (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= mesh.V.rows())) {
    throw std::invalid_argument("WriteMesh: triangle index out of range");
  }
}

}  // namespace

Mesh ReadObj(const fs::path& path) {
  return internal::ParseObj(path, internal::ReadWholeFile(path), nullptr);
}

Mesh ReadObjGroup(const fs::path& path, const std::string& group) {
  return internal::ParseObj(path, internal::ReadWholeFile(path), &group);
}

Mesh ReadPly(const fs::path& path) {
  return internal::ParsePly(path, internal::ReadWholeFile(path));
}

Mesh ReadMesh(const fs::path& path) {
  const std::string extension = LowercaseExtension(path);
  if (extension == ".obj") return ReadObj(path);
  if (extension == ".ply") return ReadPly(path);
  FailExtension(path);
}

void WriteMesh(const fs::path& path, const Mesh& mesh, MeshFormat format) {
  CheckWritable(mesh);
  switch (format) {
    case MeshFormat::kObj:
      internal::WriteFileAtomically(path, internal::ObjText(mesh));
      return;
    case MeshFormat::kPlyAscii:
      internal::WriteFileAtomically(path, internal::PlyAsciiText(mesh));
      return;
    case MeshFormat::kPlyBinary:
      internal::WriteFileAtomically(path, internal::PlyBinaryBytes(mesh));
      return;
  }
  throw std::invalid_argument("WriteMesh: unknown format");
}

void WriteMesh(const fs::path& path, const Mesh& mesh) {
  const std::string extension = LowercaseExtension(path);
  if (extension == ".obj") return WriteMesh(path, mesh, MeshFormat::kObj);
  if (extension == ".ply") return WriteMesh(path, mesh, MeshFormat::kPlyBinary);
  FailExtension(path);
}

}  // namespace scanimate
