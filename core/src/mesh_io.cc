#include "scanimate/core/mesh_io.h"

#include "file_util.h"

#include <fcntl.h>
#include <tiny_obj_loader.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "scanimate/core/error.h"

namespace scanimate {
namespace {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------
// Shared helpers.

[[noreturn]] void Fail(const fs::path& path, const std::string& what) {
  throw InputError(path.string() + ": " + what);
}

[[noreturn]] void FailLine(const fs::path& path, std::size_t line, const std::string& what) {
  Fail(path, "line " + std::to_string(line) + ": " + what);
}

// A token quoted for a message, shortened when long.
std::string Quote(std::string_view token) {
  constexpr std::size_t kMaxShown = 40;
  if (token.size() > kMaxShown) return "'" + std::string(token.substr(0, kMaxShown)) + "...'";
  return "'" + std::string(token) + "'";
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

std::string LowercaseExtension(const fs::path& path) {
  std::string extension = path.extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return extension;
}

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// Splits text into lines. A line ends at '\n' (a '\r' before it dropped) and,
// with `lone_cr_ends_line`, also at a '\r' not followed by '\n' (as
// tinyobjloader does).
class LineReader {
 public:
  LineReader(std::string_view text, bool lone_cr_ends_line)
      : text_(text), lone_cr_ends_line_(lone_cr_ends_line) {}

  bool Next(std::string_view* line) {
    if (position_ >= text_.size()) return false;
    std::size_t end = position_;
    std::size_t next = text_.size();
    for (; end < text_.size(); ++end) {
      if (text_[end] == '\n') {
        next = end + 1;
        break;
      }
      if (text_[end] == '\r') {
        if (end + 1 < text_.size() && text_[end + 1] == '\n') {
          next = end + 2;
          break;
        }
        if (lone_cr_ends_line_) {
          next = end + 1;
          break;
        }
      }
    }
    *line = text_.substr(position_, end - position_);
    if (!line->empty() && line->back() == '\r') line->remove_suffix(1);
    position_ = next;
    ++line_number_;
    return true;
  }
  // 1-based number of the line last returned.
  std::size_t line_number() const { return line_number_; }
  // Offset just past the line last returned.
  std::size_t position() const { return position_; }

 private:
  std::string_view text_;
  bool lone_cr_ends_line_;
  std::size_t position_ = 0;
  std::size_t line_number_ = 0;
};

// Whitespace-separated tokens of one line.
class Tokens {
 public:
  explicit Tokens(std::string_view line) : line_(line) {}
  bool Next(std::string_view* token) {
    while (position_ < line_.size() && IsBlank(line_[position_])) ++position_;
    if (position_ >= line_.size()) return false;
    const std::size_t start = position_;
    while (position_ < line_.size() && !IsBlank(line_[position_])) ++position_;
    *token = line_.substr(start, position_ - start);
    return true;
  }
  // The rest of the line without surrounding blanks.
  std::string_view Rest() const {
    std::size_t start = position_;
    std::size_t end = line_.size();
    while (start < end && IsBlank(line_[start])) ++start;
    while (end > start && IsBlank(line_[end - 1])) --end;
    return line_.substr(start, end - start);
  }
  std::size_t CountRemaining() const {
    Tokens copy = *this;
    std::size_t count = 0;
    std::string_view ignored;
    while (copy.Next(&ignored)) ++count;
    return count;
  }

 private:
  std::string_view line_;
  std::size_t position_ = 0;
};

std::string_view StripPlus(std::string_view token) {
  if (token.size() > 1 && token[0] == '+' && token[1] != '-' && token[1] != '+') {
    token.remove_prefix(1);
  }
  return token;
}

// Correctly rounded; the whole token must be a number.
bool ParseDouble(std::string_view token, double* value) {
  token = StripPlus(token);
  const char* end = token.data() + token.size();
  const auto [stop, ec] = std::from_chars(token.data(), end, *value);
  return ec == std::errc() && stop == end;
}

bool ParseInteger(std::string_view token, std::int64_t* value) {
  token = StripPlus(token);
  const char* end = token.data() + token.size();
  const auto [stop, ec] = std::from_chars(token.data(), end, *value);
  return ec == std::errc() && stop == end;
}

template <typename T>
T LoadLittleEndian(const char* bytes) {
  if constexpr (sizeof(T) == 1) {
    T value;
    std::memcpy(&value, bytes, 1);
    return value;
  } else {
    using Bits =
        std::conditional_t<sizeof(T) == 2, std::uint16_t,
                           std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>;
    Bits bits;
    std::memcpy(&bits, bytes, sizeof(T));
    if constexpr (std::endian::native == std::endian::big) {
      if constexpr (sizeof(T) == 2) bits = __builtin_bswap16(bits);
      if constexpr (sizeof(T) == 4) bits = __builtin_bswap32(bits);
      if constexpr (sizeof(T) == 8) bits = __builtin_bswap64(bits);
    }
    return std::bit_cast<T>(bits);
  }
}

template <typename T>
void AppendLittleEndian(T value, std::string* out) {
  char bytes[sizeof(T)];
  if constexpr (sizeof(T) == 1) {
    std::memcpy(bytes, &value, 1);
  } else {
    using Bits = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>;
    Bits bits = std::bit_cast<Bits>(value);
    if constexpr (std::endian::native == std::endian::big) {
      if constexpr (sizeof(T) == 4) bits = __builtin_bswap32(bits);
      if constexpr (sizeof(T) == 8) bits = __builtin_bswap64(bits);
    }
    std::memcpy(bytes, &bits, sizeof(T));
  }
  out->append(bytes, sizeof(T));
}

// Fan triangulation of one polygon: (p0, p[i], p[i+1]).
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

// ---------------------------------------------------------------------------
// OBJ.

// What a line-by-line pass finds, with line numbers for messages.
// tinyobjloader parses the structure; this pass checks what it accepts
// silently (non-numeric coordinates and indices) and parses coordinates
// correctly rounded (Debian's tinyobjloader target stores float).
struct ObjScan {
  std::vector<double> coordinates;                   // 3 per vertex
  std::vector<std::size_t> face_line;                // per face
  std::vector<int> face_group_set;                   // per face: index into group_sets, -1 if none
  std::vector<std::vector<std::string>> group_sets;  // names in force (o and g)
  std::vector<std::string> group_names;              // unique, in order of first appearance
};

ObjScan ScanObj(const fs::path& path, std::string_view text) {
  ObjScan scan;
  std::set<std::string> seen_names;
  std::string object;
  std::vector<std::string> groups;
  auto open_group_set = [&]() {
    std::vector<std::string> names;
    if (!object.empty()) names.push_back(object);
    names.insert(names.end(), groups.begin(), groups.end());
    for (const std::string& name : names) {
      if (seen_names.insert(name).second) scan.group_names.push_back(name);
    }
    scan.group_sets.push_back(std::move(names));
  };

  LineReader lines(text, /*lone_cr_ends_line=*/true);
  std::string_view line;
  while (lines.Next(&line)) {
    Tokens tokens(line);
    std::string_view keyword;
    if (!tokens.Next(&keyword) || keyword[0] == '#') continue;
    const std::size_t line_number = lines.line_number();
    if (keyword == "v") {
      const std::size_t vertex = scan.coordinates.size() / 3 + 1;
      for (int k = 0; k < 3; ++k) {
        std::string_view token;
        if (!tokens.Next(&token)) {
          FailLine(path, line_number,
                   "vertex " + std::to_string(vertex) + " has " + std::to_string(k) +
                       " coordinates, 3 needed");
        }
        double value;
        if (!ParseDouble(token, &value)) {
          FailLine(path, line_number,
                   "vertex " + std::to_string(vertex) + ": coordinate " + Quote(token) +
                       " is not a number");
        }
        if (!std::isfinite(value)) {
          FailLine(path, line_number,
                   "vertex " + std::to_string(vertex) + ": coordinate " + Quote(token) +
                       " is not finite");
        }
        scan.coordinates.push_back(value);
      }
    } else if (keyword == "f") {
      const std::size_t face = scan.face_line.size() + 1;
      std::size_t count = 0;
      std::string_view token;
      while (tokens.Next(&token)) {
        const std::string_view index = token.substr(0, token.find('/'));
        std::int64_t value;
        if (!ParseInteger(index, &value)) {
          FailLine(path, line_number,
                   "face " + std::to_string(face) + ": vertex index " + Quote(index) +
                       " is not an integer");
        }
        if (value == 0) {
          FailLine(path, line_number,
                   "face " + std::to_string(face) + ": vertex index 0 (OBJ counts from 1)");
        }
        if (value > std::numeric_limits<int>::max() || value < std::numeric_limits<int>::min()) {
          FailLine(
              path, line_number,
              "face " + std::to_string(face) + ": vertex index " + Quote(index) + " out of range");
        }
        ++count;
      }
      if (count < 3) {
        FailLine(path, line_number,
                 "face " + std::to_string(face) + " has " + std::to_string(count) +
                     " vertices, at least 3 needed");
      }
      if (count > std::numeric_limits<unsigned char>::max()) {
        FailLine(path, line_number,
                 "face " + std::to_string(face) + " has " + std::to_string(count) +
                     " vertices, at most 255 supported");
      }
      scan.face_line.push_back(line_number);
      scan.face_group_set.push_back(static_cast<int>(scan.group_sets.size()) - 1);
    } else if (keyword == "o") {
      object = std::string(tokens.Rest());
      groups.clear();
      open_group_set();
    } else if (keyword == "g") {
      groups.clear();
      std::string_view name;
      while (tokens.Next(&name)) groups.emplace_back(name);
      open_group_set();
    }
  }
  return scan;
}

// Turns a tinyobjloader message ("... line 12.)") into "<file>: line 12: ...".
[[noreturn]] void FailWithLoaderError(const fs::path& path, std::string message) {
  while (!message.empty() && std::isspace(static_cast<unsigned char>(message.back()))) {
    message.pop_back();
  }
  if (message.empty()) message = "tinyobjloader could not parse the file";
  const std::size_t at = message.find("line ");
  if (at != std::string::npos) {
    std::size_t line = 0;
    const char* begin = message.data() + at + 5;
    const auto [stop, ec] = std::from_chars(begin, message.data() + message.size(), line);
    if (ec == std::errc() && stop != begin) FailLine(path, line, message);
  }
  Fail(path, message);
}

Mesh ReadObjImpl(const fs::path& path, const std::string* group) {
  const std::string text = ReadWholeFile(path);
  const ObjScan scan = ScanObj(path, text);

  // Which faces to keep.
  std::vector<char> set_selected(scan.group_sets.size(), group == nullptr);
  if (group != nullptr) {
    if (std::find(scan.group_names.begin(), scan.group_names.end(), *group) ==
        scan.group_names.end()) {
      if (scan.group_names.empty()) Fail(path, "no group '" + *group + "': the file has none");
      constexpr std::size_t kMaxListed = 20;
      std::string available;
      for (std::size_t i = 0; i < std::min(kMaxListed, scan.group_names.size()); ++i) {
        available += (i > 0 ? ", " : "") + scan.group_names[i];
      }
      if (scan.group_names.size() > kMaxListed) {
        available += ", ... (" + std::to_string(scan.group_names.size() - kMaxListed) + " more)";
      }
      Fail(path, "no group '" + *group + "'; available: " + available);
    }
    for (std::size_t s = 0; s < scan.group_sets.size(); ++s) {
      const auto& names = scan.group_sets[s];
      set_selected[s] = std::find(names.begin(), names.end(), *group) != names.end();
    }
  }

  tinyobj::ObjReaderConfig config;
  config.triangulate = false;  // fan-triangulated below, in a known order
  config.vertex_color = false;
  tinyobj::ObjReader reader;
  if (!reader.ParseFromString(text, /*mtl_text=*/"", config)) {
    FailWithLoaderError(path, reader.Error());
  }
  const tinyobj::attrib_t& attrib = reader.GetAttrib();
  const std::size_t num_vertices = scan.coordinates.size() / 3;
  if (attrib.vertices.size() != scan.coordinates.size()) {
    Fail(path, "tinyobjloader found " + std::to_string(attrib.vertices.size() / 3) +
                   " vertices, the line scan " + std::to_string(num_vertices) +
                   ": unsupported OBJ syntax");
  }
  for (std::size_t i = 0; i < attrib.vertices.size(); ++i) {
    const double loaded = attrib.vertices[i];
    const double scanned = scan.coordinates[i];
    if (std::isfinite(loaded) &&
        std::abs(loaded - scanned) > 1e-5 * std::max(1.0, std::abs(scanned))) {
      Fail(path, "tinyobjloader and the line scan disagree on vertex " + std::to_string(i / 3 + 1) +
                     ": unsupported OBJ syntax");
    }
  }

  std::size_t loaded_faces = 0;
  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    loaded_faces += shape.mesh.num_face_vertices.size();
  }
  if (loaded_faces != scan.face_line.size()) {
    Fail(path, "tinyobjloader found " + std::to_string(loaded_faces) + " faces, the line scan " +
                   std::to_string(scan.face_line.size()) + ": unsupported OBJ syntax");
  }

  std::vector<int> triangles;
  std::vector<int> polygon;
  std::size_t face = 0;
  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    std::size_t offset = 0;
    for (const unsigned char count : shape.mesh.num_face_vertices) {
      if (offset + count > shape.mesh.indices.size()) {
        Fail(path, "tinyobjloader returned inconsistent face data");
      }
      polygon.clear();
      for (std::size_t k = 0; k < count; ++k) {
        const int index = shape.mesh.indices[offset + k].vertex_index;
        if (index < 0 || static_cast<std::size_t>(index) >= num_vertices) {
          FailLine(path, scan.face_line[face],
                   "face " + std::to_string(face + 1) + ": vertex index " +
                       std::to_string(static_cast<std::int64_t>(index) + 1) +
                       " out of range (the file has " + std::to_string(num_vertices) +
                       " vertices)");
        }
        polygon.push_back(index);
      }
      offset += count;
      const int set = scan.face_group_set[face];
      const bool selected = group == nullptr || (set >= 0 && set_selected[set]);
      if (selected) AppendFan(polygon.data(), polygon.size(), &triangles);
      ++face;
    }
  }
  Mesh mesh;
  if (group == nullptr) {
    mesh.V.resize(static_cast<Eigen::Index>(num_vertices), 3);
    std::copy(scan.coordinates.begin(), scan.coordinates.end(), mesh.V.data());
    mesh.F = ToTriangles(triangles);
    return mesh;
  }
  // Compact to the referenced vertices, keeping their relative order.
  std::vector<int> new_index(num_vertices, -1);
  for (const int v : triangles) new_index[v] = 0;
  int kept = 0;
  for (int& index : new_index) {
    if (index == 0) index = kept++;
  }
  mesh.V.resize(kept, 3);
  for (std::size_t v = 0; v < num_vertices; ++v) {
    if (new_index[v] < 0) continue;
    for (int k = 0; k < 3; ++k) mesh.V(new_index[v], k) = scan.coordinates[3 * v + k];
  }
  for (int& v : triangles) v = new_index[v];
  mesh.F = ToTriangles(triangles);
  return mesh;
}

// ---------------------------------------------------------------------------
// PLY.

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
          if (property.name == std::string_view("xyz" + k, 1)) {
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
  Mesh mesh;
  mesh.V.resize(static_cast<Eigen::Index>(num_vertices), 3);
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
          mesh.V(i, axis) = value;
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
  mesh.F = ToTriangles(triangles);
  return mesh;
}

// ---------------------------------------------------------------------------
// Writing.

void CheckWritable(const Mesh& mesh) {
  if (!mesh.V.allFinite()) throw std::invalid_argument("WriteMesh: non-finite vertex coordinate");
  if (mesh.F.size() > 0 && (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= mesh.V.rows())) {
    throw std::invalid_argument("WriteMesh: triangle index out of range");
  }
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

std::string ObjText(const Mesh& mesh) {
  std::string out = "# scanimate: " + std::to_string(mesh.V.rows()) + " vertices, " +
                    std::to_string(mesh.F.rows()) + " triangles\n";
  out.reserve(out.size() + 64 * mesh.V.rows() + 24 * mesh.F.rows());
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    AppendFormatted(&out, "v %.17g %.17g %.17g\n", mesh.V(v, 0), mesh.V(v, 1), mesh.V(v, 2));
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    AppendFormatted(&out, "f %ld %ld %ld\n", mesh.F(f, 0) + 1L, mesh.F(f, 1) + 1L,
                    mesh.F(f, 2) + 1L);
  }
  return out;
}

std::string PlyHeaderText(const Mesh& mesh, bool binary) {
  return std::string("ply\nformat ") + (binary ? "binary_little_endian" : "ascii") +
         " 1.0\ncomment written by scanimate\nelement vertex " + std::to_string(mesh.V.rows()) +
         "\nproperty double x\nproperty double y\nproperty double z\nelement face " +
         std::to_string(mesh.F.rows()) + "\nproperty list uchar int vertex_indices\nend_header\n";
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

}  // namespace

Mesh ReadObj(const fs::path& path) { return ReadObjImpl(path, nullptr); }

Mesh ReadObjGroup(const fs::path& path, const std::string& group) {
  return ReadObjImpl(path, &group);
}

Mesh ReadPly(const fs::path& path) {
  const std::string text = ReadWholeFile(path);
  const PlyHeader header = ParsePlyHeader(path, text);
  const std::size_t data_size = text.size() - header.data_offset;
  if (header.binary) {
    PlyBinarySource source(path, text, header.data_offset);
    return ReadPlyData(header, data_size, source);
  }
  PlyAsciiSource source(path, std::string_view(text).substr(header.data_offset),
                        header.header_lines);
  return ReadPlyData(header, data_size, source);
}

Mesh ReadMesh(const fs::path& path) {
  const std::string extension = LowercaseExtension(path);
  if (extension == ".obj") return ReadObj(path);
  if (extension == ".ply") return ReadPly(path);
  Fail(path, "unknown mesh file extension " + Quote(extension) + " (expected .obj or .ply)");
}

void WriteMesh(const fs::path& path, const Mesh& mesh, MeshFormat format) {
  CheckWritable(mesh);
  switch (format) {
    case MeshFormat::kObj:
      internal::WriteFileAtomically(path, ObjText(mesh));
      return;
    case MeshFormat::kPlyAscii:
      internal::WriteFileAtomically(path, PlyAsciiText(mesh));
      return;
    case MeshFormat::kPlyBinary:
      internal::WriteFileAtomically(path, PlyBinaryBytes(mesh));
      return;
  }
  throw std::invalid_argument("WriteMesh: unknown format");
}

void WriteMesh(const fs::path& path, const Mesh& mesh) {
  const std::string extension = LowercaseExtension(path);
  if (extension == ".obj") return WriteMesh(path, mesh, MeshFormat::kObj);
  if (extension == ".ply") return WriteMesh(path, mesh, MeshFormat::kPlyBinary);
  Fail(path, "unknown mesh file extension " + Quote(extension) + " (expected .obj or .ply)");
}

}  // namespace scanimate
