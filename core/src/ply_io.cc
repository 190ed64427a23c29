// PLY, ASCII and binary little-endian: the header, then the data of each
// element in order. Only the vertex coordinates and the face index lists are
// kept; other elements and properties are read past.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "mesh_io_internal.h"
#include "text_tokens.h"

namespace scanimate::internal {
namespace {

namespace fs = std::filesystem;

enum class PlyType : unsigned char {
  kInt8,
  kUint8,
  kInt16,
  kUint16,
  kInt32,
  kUint32,
  kFloat32,
  kFloat64
};

bool ParsePlyType(std::string_view name, PlyType* type) {
  static constexpr std::pair<std::string_view, PlyType> kTypes[] = {
      {"char", PlyType::kInt8},       {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},     {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16},   {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},     {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32},   {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64},
  };
  for (const auto& [type_name, value] : kTypes) {
    if (name == type_name) {
      *type = value;
      return true;
    }
  }
  return false;
}

std::size_t PlyTypeSize(PlyType type) {
  switch (type) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 0;
}

bool IsIntegerType(PlyType type) { return type != PlyType::kFloat32 && type != PlyType::kFloat64; }

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // of the value, or of a list's items
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;  // lists only
  std::size_t line = 0;
};

struct PlyElement {
  std::string name;
  std::int64_t count = 0;
  std::vector<PlyProperty> properties;
  std::size_t line = 0;
};

struct PlyHeader {
  bool binary = false;
  std::vector<PlyElement> elements;
  std::size_t data_offset = 0;  // first byte after end_header's line
  std::size_t header_lines = 0;
  // The parts the mesh is made of.
  int vertex_element = -1;
  int face_element = -1;
  int coordinate_property[3] = {-1, -1, -1};  // x y z in the vertex element
  int index_property = -1;                    // vertex_indices in the face element
};

PlyHeader ParsePlyHeader(const fs::path& path, std::string_view text) {
  PlyHeader header;
  LineReader lines(text, /*lone_cr_ends_line=*/false);
  std::string_view line;
  if (!lines.Next(&line) || Tokens(line).Rest() != "ply") {
    FailLine(path, 1, "not a PLY file (the first line is not 'ply')");
  }
  bool has_format = false;
  bool ended = false;
  while (!ended && lines.Next(&line)) {
    const std::size_t n = lines.line_number();
    Tokens tokens(line);
    std::string_view keyword;
    if (!tokens.Next(&keyword) || keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "end_header") {
      ended = true;
    } else if (keyword == "format") {
      std::string_view kind, version;
      tokens.Next(&kind);
      tokens.Next(&version);
      if (kind == "ascii") {
        header.binary = false;
      } else if (kind == "binary_little_endian") {
        header.binary = true;
      } else if (kind == "binary_big_endian") {
        FailLine(path, n,
                 "big-endian binary PLY is not supported; convert it to binary_little_endian or "
                 "ascii");
      } else {
        FailLine(path, n, "unknown PLY format " + Quote(kind));
      }
      if (version != "1.0") FailLine(path, n, "unsupported PLY version " + Quote(version));
      has_format = true;
    } else if (keyword == "element") {
      std::string_view name, count;
      if (!tokens.Next(&name) || !tokens.Next(&count)) {
        FailLine(path, n, "element line needs a name and a count");
      }
      PlyElement element;
      element.name = std::string(name);
      element.line = n;
      if (!ParseInteger(count, &element.count) || element.count < 0 ||
          element.count > std::numeric_limits<int>::max()) {
        FailLine(path, n, "element '" + element.name + "': bad count " + Quote(count));
      }
      for (const PlyElement& other : header.elements) {
        if (other.name == element.name)
          FailLine(path, n, "duplicate element '" + element.name + "'");
      }
      header.elements.push_back(std::move(element));
    } else if (keyword == "property") {
      if (header.elements.empty()) FailLine(path, n, "property before any element");
      PlyProperty property;
      property.line = n;
      std::string_view type;
      if (!tokens.Next(&type)) FailLine(path, n, "property line without a type");
      if (type == "list") {
        property.is_list = true;
        std::string_view count_type;
        if (!tokens.Next(&count_type) || !tokens.Next(&type)) {
          FailLine(path, n, "list property needs a count type and an item type");
        }
        if (!ParsePlyType(count_type, &property.count_type)) {
          FailLine(path, n, "unknown property type " + Quote(count_type));
        }
        if (!IsIntegerType(property.count_type)) {
          FailLine(path, n, "list count type " + Quote(count_type) + " is not an integer type");
        }
      }
      if (!ParsePlyType(type, &property.type)) {
        FailLine(path, n, "unknown property type " + Quote(type));
      }
      std::string_view name;
      if (!tokens.Next(&name)) FailLine(path, n, "property without a name");
      property.name = std::string(name);
      header.elements.back().properties.push_back(std::move(property));
    } else {
      FailLine(path, n, "unknown header keyword " + Quote(keyword));
    }
  }
  if (!ended) Fail(path, "the header has no end_header line (not a PLY file, or truncated)");
  if (!has_format) Fail(path, "the header has no format line");
  header.data_offset = lines.position();
  header.header_lines = lines.line_number();

  for (std::size_t e = 0; e < header.elements.size(); ++e) {
    const PlyElement& element = header.elements[e];
    if (element.name == "vertex") {
      header.vertex_element = static_cast<int>(e);
      for (std::size_t p = 0; p < element.properties.size(); ++p) {
        const PlyProperty& property = element.properties[p];
        if (property.is_list) {
          FailLine(path, property.line,
                   "list property '" + property.name + "' in element 'vertex' is not supported");
        }
        for (int k = 0; k < 3; ++k) {
          if (property.name == std::string_view("xyz").substr(k, 1)) {
            header.coordinate_property[k] = static_cast<int>(p);
          }
        }
      }
      for (int k = 0; k < 3; ++k) {
        if (header.coordinate_property[k] < 0) {
          FailLine(path, element.line,
                   std::string("element 'vertex' has no property '") + "xyz"[k] + "'");
        }
      }
    } else if (element.name == "face") {
      header.face_element = static_cast<int>(e);
      for (std::size_t p = 0; p < element.properties.size(); ++p) {
        const PlyProperty& property = element.properties[p];
        if (property.name != "vertex_indices" && property.name != "vertex_index") continue;
        if (!property.is_list) {
          FailLine(path, property.line, "property '" + property.name + "' is not a list");
        }
        if (!IsIntegerType(property.type)) {
          FailLine(path, property.line,
                   "list '" + property.name + "' has a non-integer index type");
        }
        header.index_property = static_cast<int>(p);
        break;
      }
      if (header.index_property < 0) {
        FailLine(path, element.line, "element 'face' has no list property 'vertex_indices'");
      }
    }
  }
  if (header.vertex_element < 0) Fail(path, "the header has no element 'vertex'");
  return header;
}

// Reads ASCII PLY data: one element instance per line.
class PlyAsciiSource {
 public:
  PlyAsciiSource(const fs::path& path, std::string_view text, std::size_t first_line)
      : path_(path), lines_(text, /*lone_cr_ends_line=*/false), first_line_(first_line) {}

  void Begin(const PlyElement& element, std::int64_t index) {
    element_ = &element;
    index_ = index;
    std::string_view line;
    do {
      if (!lines_.Next(&line)) {
        Fail(path_, "line " + std::to_string(first_line_ + lines_.line_number() + 1) +
                        ": unexpected end of file at " + element.name + " " +
                        std::to_string(index) + " (the header declares " +
                        std::to_string(element.count) + ")");
      }
    } while (Tokens(line).CountRemaining() == 0);
    tokens_ = Tokens(line);
  }
  void End() {
    const std::size_t left = tokens_.CountRemaining();
    if (left > 0) Error(std::to_string(left) + " values left over at the end of the line");
  }
  double ReadReal(PlyType /*type*/) {
    const std::string_view token = Next();
    double value;
    if (!ParseDouble(token, &value)) Error("value " + Quote(token) + " is not a number");
    return value;
  }
  std::int64_t ReadInteger(PlyType /*type*/) {
    const std::string_view token = Next();
    std::int64_t value;
    if (!ParseInteger(token, &value)) Error("value " + Quote(token) + " is not an integer");
    return value;
  }
  void Skip(PlyType type) {
    if (IsIntegerType(type)) {
      ReadInteger(type);
    } else {
      ReadReal(type);
    }
  }
  void SkipItems(PlyType type, std::int64_t count) {
    if (static_cast<std::int64_t>(tokens_.CountRemaining()) < count) {
      Error("the list has fewer than its " + std::to_string(count) + " values");
    }
    for (std::int64_t i = 0; i < count; ++i) Skip(type);
  }
  [[noreturn]] void Error(const std::string& what) const {
    Fail(path_, "line " + std::to_string(first_line_ + lines_.line_number()) + " (" +
                    element_->name + " " + std::to_string(index_) + "): " + what);
  }

 private:
  std::string_view Next() {
    std::string_view token;
    if (!tokens_.Next(&token)) Error("too few values on the line");
    return token;
  }

  const fs::path& path_;
  LineReader lines_;
  std::size_t first_line_;
  Tokens tokens_{std::string_view()};
  const PlyElement* element_ = nullptr;
  std::int64_t index_ = 0;
};

// Reads binary little-endian PLY data.
class PlyBinarySource {
 public:
  PlyBinarySource(const fs::path& path, std::string_view text, std::size_t offset)
      : path_(path), text_(text), position_(offset) {}

  void Begin(const PlyElement& element, std::int64_t index) {
    element_ = &element;
    index_ = index;
  }
  void End() {}
  double ReadReal(PlyType type) {
    const char* bytes = Take(PlyTypeSize(type));
    switch (type) {
      case PlyType::kFloat32:
        return LoadLittleEndian<float>(bytes);
      case PlyType::kFloat64:
        return LoadLittleEndian<double>(bytes);
      default:
        return static_cast<double>(Decode(type, bytes));
    }
  }
  std::int64_t ReadInteger(PlyType type) { return Decode(type, Take(PlyTypeSize(type))); }
  void Skip(PlyType type) { Take(PlyTypeSize(type)); }
  void SkipItems(PlyType type, std::int64_t count) {
    const std::uint64_t bytes = static_cast<std::uint64_t>(count) * PlyTypeSize(type);
    if (bytes > text_.size() - position_) Truncated();
    position_ += bytes;
  }
  [[noreturn]] void Error(const std::string& what) const {
    Fail(path_, element_->name + " " + std::to_string(index_) + ": " + what);
  }

 private:
  const char* Take(std::size_t size) {
    if (size > text_.size() - position_) Truncated();
    const char* bytes = text_.data() + position_;
    position_ += size;
    return bytes;
  }
  [[noreturn]] void Truncated() const {
    Error("truncated file (it ends at byte " + std::to_string(text_.size()) + ")");
  }
  static std::int64_t Decode(PlyType type, const char* bytes) {
    switch (type) {
      case PlyType::kInt8:
        return LoadLittleEndian<std::int8_t>(bytes);
      case PlyType::kUint8:
        return LoadLittleEndian<std::uint8_t>(bytes);
      case PlyType::kInt16:
        return LoadLittleEndian<std::int16_t>(bytes);
      case PlyType::kUint16:
        return LoadLittleEndian<std::uint16_t>(bytes);
      case PlyType::kInt32:
        return LoadLittleEndian<std::int32_t>(bytes);
      case PlyType::kUint32:
        return LoadLittleEndian<std::uint32_t>(bytes);
      case PlyType::kFloat32:
        return static_cast<std::int64_t>(LoadLittleEndian<float>(bytes));
      case PlyType::kFloat64:
        return static_cast<std::int64_t>(LoadLittleEndian<double>(bytes));
    }
    return 0;
  }

  const fs::path& path_;
  std::string_view text_;
  std::size_t position_;
  const PlyElement* element_ = nullptr;
  std::int64_t index_ = 0;
};

template <typename Source>
Mesh ReadPlyData(const PlyHeader& header, std::size_t data_size, Source& source) {
  const PlyElement& vertex_element = header.elements[header.vertex_element];
  const std::int64_t num_vertices = vertex_element.count;
  // Storage grows with what the data holds, not with the declared counts: a
  // header may declare 2^31 vertices over a few bytes. Each instance takes at
  // least 2 bytes in ASCII and 1 in binary, so the reservations below are
  // bounded by the file's size.
  std::vector<double> coordinates;  // 3 per vertex
  coordinates.reserve(3 *
                      static_cast<std::size_t>(std::min<std::int64_t>(num_vertices, data_size)));
  std::vector<int> triangles;
  if (header.face_element >= 0) {
    const std::int64_t faces = header.elements[header.face_element].count;
    triangles.reserve(3 * static_cast<std::size_t>(std::min<std::int64_t>(faces, data_size / 8)));
  }
  std::vector<int> polygon;
  for (std::size_t e = 0; e < header.elements.size(); ++e) {
    const PlyElement& element = header.elements[e];
    const bool is_vertex = static_cast<int>(e) == header.vertex_element;
    const bool is_face = static_cast<int>(e) == header.face_element;
    for (std::int64_t i = 0; i < element.count; ++i) {
      source.Begin(element, i);
      if (is_vertex) coordinates.resize(coordinates.size() + 3);
      for (std::size_t p = 0; p < element.properties.size(); ++p) {
        const PlyProperty& property = element.properties[p];
        const int index = static_cast<int>(p);
        if (is_vertex) {
          int axis = -1;
          for (int k = 0; k < 3; ++k) {
            if (header.coordinate_property[k] == index) axis = k;
          }
          if (axis < 0) {
            source.Skip(property.type);
            continue;
          }
          const double value = source.ReadReal(property.type);
          if (!std::isfinite(value)) {
            source.Error(std::string("coordinate ") + "xyz"[axis] + " is not finite");
          }
          coordinates[3 * static_cast<std::size_t>(i) + axis] = value;
        } else if (!property.is_list) {
          source.Skip(property.type);
        } else {
          const std::int64_t count = source.ReadInteger(property.count_type);
          if (count < 0) source.Error("bad list count " + std::to_string(count));
          if (!is_face || index != header.index_property) {
            source.SkipItems(property.type, count);
            continue;
          }
          if (count < 3) {
            source.Error("has " + std::to_string(count) + " vertices, at least 3 needed");
          }
          polygon.clear();
          for (std::int64_t k = 0; k < count; ++k) {
            const std::int64_t vertex = source.ReadInteger(property.type);
            if (vertex < 0 || vertex >= num_vertices) {
              source.Error("vertex index " + std::to_string(vertex) + " out of range (" +
                           std::to_string(num_vertices) + " vertices)");
            }
            polygon.push_back(static_cast<int>(vertex));
          }
          AppendFan(polygon.data(), polygon.size(), &triangles);
        }
      }
      source.End();
    }
  }
  Mesh mesh;
  mesh.V =
      Eigen::Map<const Vertices>(coordinates.data(), static_cast<Eigen::Index>(num_vertices), 3);
  mesh.F = ToTriangles(triangles);
  return mesh;
}

std::string PlyHeaderText(const Mesh& mesh, bool binary) {
  return std::string("ply\nformat ") + (binary ? "binary_little_endian" : "ascii") +
         " 1.0\ncomment written by scanimate\nelement vertex " + std::to_string(mesh.V.rows()) +
         "\nproperty double x\nproperty double y\nproperty double z\nelement face " +
         std::to_string(mesh.F.rows()) + "\nproperty list uchar int vertex_indices\nend_header\n";
}

}  // namespace

Mesh ParsePly(const fs::path& path, std::string_view text) {
  const PlyHeader header = ParsePlyHeader(path, text);
  const std::size_t data_size = text.size() - header.data_offset;
  if (header.binary) {
    PlyBinarySource source(path, text, header.data_offset);
    return ReadPlyData(header, data_size, source);
  }
  PlyAsciiSource source(path, text.substr(header.data_offset), header.header_lines);
  return ReadPlyData(header, data_size, source);
}

std::string PlyAsciiText(const Mesh& mesh) {
  std::string out = PlyHeaderText(mesh, /*binary=*/false);
  out.reserve(out.size() + 64 * mesh.V.rows() + 24 * mesh.F.rows());
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    AppendFormatted(&out, "%.17g %.17g %.17g\n", mesh.V(v, 0), mesh.V(v, 1), mesh.V(v, 2));
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    AppendFormatted(&out, "3 %ld %ld %ld\n", static_cast<long>(mesh.F(f, 0)),
                    static_cast<long>(mesh.F(f, 1)), static_cast<long>(mesh.F(f, 2)));
  }
  return out;
}

std::string PlyBinaryBytes(const Mesh& mesh) {
  std::string out = PlyHeaderText(mesh, /*binary=*/true);
  out.reserve(out.size() + 24 * mesh.V.rows() + 13 * mesh.F.rows());
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    for (int k = 0; k < 3; ++k) AppendLittleEndian<double>(mesh.V(v, k), &out);
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    AppendLittleEndian<std::uint8_t>(3, &out);
    for (int k = 0; k < 3; ++k) AppendLittleEndian<std::int32_t>(mesh.F(f, k), &out);
  }
  return out;
}

}  // namespace scanimate::internal
