#include "scanimate/core/mesh_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "scanimate/core/error.h"
#include "testing/input_error.h"
#include "testing/temp_folder.h"

namespace scanimate {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class MeshIoTest : public ::testing::Test {
 protected:
  fs::path Write(const std::string& name, const std::string& content) {
    const fs::path path = dir_ / name;
    std::ofstream out(path, std::ios::binary);
    out << content;
    return path;
  }

  std::vector<std::string> Entries() const {
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(dir_)) {
      names.push_back(entry.path().filename().string());
    }
    return names;
  }

  test_support::TempFolder folder_{"mesh_io"};
  const fs::path& dir_ = folder_.path();
};

using test_support::InputErrorOf;

// Values that need all 17 digits, in no particular order.
Mesh AwkwardMesh() {
  Mesh mesh;
  mesh.V.resize(5, 3);
  mesh.V << 1.0 / 3, -2.0 / 7, M_PI * 1e5,  //
      0.1, 0.2, 0.30000000000000004,        //
      -1e-300, 6.02214076e23, 5e-324,       //
      123456.789, -0.0, 1.0 - 1e-16,        //
      std::sqrt(2.0), -std::exp(1.0), 1e-7 / 3;
  mesh.F.resize(3, 3);
  mesh.F << 4, 0, 2,  //
      1, 3, 0,        //
      2, 3, 4;
  return mesh;
}

void ExpectSameMesh(const Mesh& expected, const Mesh& actual) {
  ASSERT_EQ(expected.V.rows(), actual.V.rows());
  ASSERT_EQ(expected.F.rows(), actual.F.rows());
  for (Eigen::Index v = 0; v < expected.V.rows(); ++v) {
    for (int k = 0; k < 3; ++k) {
      // %.17g and correctly rounded parsing round-trip exactly.
      EXPECT_EQ(expected.V(v, k), actual.V(v, k)) << "vertex " << v << " axis " << k;
    }
  }
  EXPECT_EQ(expected.F, actual.F);
}

TEST_F(MeshIoTest, ObjRoundTripPreservesOrderAndValues) {
  const Mesh mesh = AwkwardMesh();
  WriteMesh(dir_ / "m.obj", mesh);
  ExpectSameMesh(mesh, ReadObj(dir_ / "m.obj"));
  ExpectSameMesh(mesh, ReadMesh(dir_ / "m.obj"));
}

TEST_F(MeshIoTest, PlyAsciiRoundTripPreservesOrderAndValues) {
  const Mesh mesh = AwkwardMesh();
  WriteMesh(dir_ / "m.ply", mesh, MeshFormat::kPlyAscii);
  ExpectSameMesh(mesh, ReadPly(dir_ / "m.ply"));
}

TEST_F(MeshIoTest, PlyBinaryRoundTripPreservesOrderAndValues) {
  const Mesh mesh = AwkwardMesh();
  WriteMesh(dir_ / "m.PLY", mesh);  // by extension: binary
  std::ifstream in(dir_ / "m.PLY", std::ios::binary);
  std::string first, second;
  std::getline(in, first);
  std::getline(in, second);
  EXPECT_EQ(second, "format binary_little_endian 1.0");
  ExpectSameMesh(mesh, ReadMesh(dir_ / "m.PLY"));
}

TEST_F(MeshIoTest, EmptyMeshRoundTrips) {
  for (const MeshFormat format :
       {MeshFormat::kObj, MeshFormat::kPlyAscii, MeshFormat::kPlyBinary}) {
    const fs::path path = dir_ / (format == MeshFormat::kObj ? "e.obj" : "e.ply");
    WriteMesh(path, Mesh(), format);
    const Mesh read = ReadMesh(path);
    EXPECT_EQ(read.V.rows(), 0);
    EXPECT_EQ(read.F.rows(), 0);
  }
}

TEST_F(MeshIoTest, ObjPolygonsAreFanTriangulated) {
  const fs::path path = Write("poly.obj",
                              "# a quad and a pentagon\n"
                              "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv -1 0.5 0\n"
                              "vt 0 0\nvn 0 0 1\n"
                              "f 1/1/1 2/1/1 3/1/1 4/1/1\r\n"
                              "f 1//1 4//1 5//1 2//1 3//1\n"
                              "f -1 -2 -3\n");
  const Mesh mesh = ReadObj(path);
  ASSERT_EQ(mesh.V.rows(), 5);
  Triangles expected(6, 3);
  expected << 0, 1, 2, 0, 2, 3,   //
      0, 3, 4, 0, 4, 1, 0, 1, 2,  //
      4, 3, 2;
  EXPECT_EQ(mesh.F, expected);
  EXPECT_EQ(mesh.V(4, 0), -1);
  EXPECT_EQ(mesh.V(4, 1), 0.5);
}

TEST_F(MeshIoTest, PlyPolygonsAreFanTriangulated) {
  const fs::path path = Write("poly.ply",
                              "ply\nformat ascii 1.0\nelement vertex 5\n"
                              "property float x\nproperty float y\nproperty float z\n"
                              "element face 2\nproperty list uchar int vertex_indices\n"
                              "end_header\n"
                              "0 0 0\n1 0 0\n1 1 0\n0 1 0\n-1 0.5 0\n"
                              "4 0 1 2 3\n5 0 3 4 1 2\n");
  Triangles expected(5, 3);
  expected << 0, 1, 2, 0, 2, 3,  //
      0, 3, 4, 0, 4, 1, 0, 1, 2;
  EXPECT_EQ(ReadPly(path).F, expected);
}

// --- OBJ errors ------------------------------------------------------------

TEST_F(MeshIoTest, ObjNonNumericCoordinateNamesLine) {
  const fs::path path = Write("bad.obj", "v 0 0 0\nv 1 0 0\n\nv 1 abc 0\nf 1 2 3\n");
  const std::string message = InputErrorOf([&] { ReadObj(path); });
  EXPECT_THAT(message, HasSubstr("bad.obj"));
  EXPECT_THAT(message, HasSubstr("line 4"));
  EXPECT_THAT(message, HasSubstr("'abc'"));
}

TEST_F(MeshIoTest, ObjMissingCoordinateNamesLine) {
  const fs::path path = Write("short.obj", "v 0 0 0\nv 1 0\n");
  const std::string message = InputErrorOf([&] { ReadObj(path); });
  EXPECT_THAT(message, HasSubstr("short.obj: line 2"));
}

TEST_F(MeshIoTest, ObjNonFiniteCoordinateRejected) {
  const fs::path path = Write("nan.obj", "v 0 0 0\nv nan 0 0\n");
  EXPECT_THAT(InputErrorOf([&] { ReadObj(path); }), HasSubstr("nan.obj: line 2"));
}

TEST_F(MeshIoTest, ObjFaceIndexOutOfRangeNamesFaceAndLine) {
  const fs::path path =
      Write("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n# comment\nf 1 2 4\n");
  const std::string message = InputErrorOf([&] { ReadObj(path); });
  EXPECT_THAT(message, HasSubstr("range.obj: line 6"));
  EXPECT_THAT(message, HasSubstr("face 2"));
  EXPECT_THAT(message, HasSubstr("out of range"));
}

TEST_F(MeshIoTest, ObjRelativeIndexBeforeFirstVertexRejected) {
  const fs::path path = Write("rel.obj", "v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 0 1 0\n");
  EXPECT_THAT(InputErrorOf([&] { ReadObj(path); }), HasSubstr("rel.obj: line 3"));
}

// The index is reported as written (-99999 was once shown as -96126).
TEST_F(MeshIoTest, ObjRelativeIndexOutOfRangeReportedAsWritten) {
  const fs::path path = Write("far.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 -99999\n");
  const std::string message = InputErrorOf([&] { ReadObj(path); });
  EXPECT_THAT(message, HasSubstr("far.obj: line 5: face 2: vertex index -99999 out of range"));
  const fs::path forward = Write("fwd.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999\n");
  EXPECT_THAT(InputErrorOf([&] { ReadObj(forward); }),
              HasSubstr("fwd.obj: line 4: face 1: vertex index 99999 out of range"));
}

TEST_F(MeshIoTest, ObjNonIntegerFaceIndexNamesLine) {
  const fs::path path = Write("idx.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n");
  const std::string message = InputErrorOf([&] { ReadObj(path); });
  EXPECT_THAT(message, HasSubstr("idx.obj: line 4"));
  EXPECT_THAT(message, HasSubstr("'x'"));
}

TEST_F(MeshIoTest, ObjZeroIndexAndShortFaceRejected) {
  const fs::path zero = Write("zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
  EXPECT_THAT(InputErrorOf([&] { ReadObj(zero); }), HasSubstr("zero.obj: line 4"));
  const fs::path two = Write("two.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n");
  EXPECT_THAT(InputErrorOf([&] { ReadObj(two); }), HasSubstr("two.obj: line 3"));
}

// Element counts the data cannot hold end in "truncated", not in an
// allocation sized by the header (a count near 2^31 asked for 48 GB).
TEST_F(MeshIoTest, PlyCountsLargerThanTheDataRejected) {
  const std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 2000000000\n"
      "property double x\nproperty double y\nproperty double z\nend_header\n";
  std::string message = InputErrorOf([&] { ReadPly(Write("big.ply", header + "abc")); });
  EXPECT_THAT(message, HasSubstr("big.ply: vertex 0: truncated"));
  const std::string ascii =
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1000000\nproperty list uchar int vertex_indices\n"
      "end_header\n0 0 0\n1 0 0\n";
  message = InputErrorOf([&] { ReadPly(Write("faces.ply", ascii)); });
  EXPECT_THAT(message, HasSubstr("faces.ply: line 12: unexpected end of file at face 0 (the "
                                 "header declares 1000000)"));
}

TEST_F(MeshIoTest, MissingFileAndUnknownExtension) {
  EXPECT_THAT(InputErrorOf([&] { ReadMesh(dir_ / "absent.obj"); }), HasSubstr("absent.obj"));
  EXPECT_THAT(InputErrorOf([&] { ReadMesh(dir_ / "mesh.stl"); }), HasSubstr("mesh.stl"));
  EXPECT_THAT(InputErrorOf([&] { WriteMesh(dir_ / "mesh.stl", AwkwardMesh()); }),
              HasSubstr("mesh.stl"));
}

// --- OBJ groups --------------------------------------------------------------

TEST_F(MeshIoTest, ReadObjGroupKeepsOnlyItsFacesAndCompactsVertices) {
  const fs::path path = Write("groups.obj",
                              "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nv 4 0 0\nv 5 0 0\n"
                              "g head\nf 1 2 3\n"
                              "g body arms\nf 2 4 6 5\n"
                              "usemtl skin\nf 6 4 2\n"
                              "o Other\nf 1 3 5\n"
                              "g body\nf 3 6 4\n");
  const Mesh body = ReadObjGroup(path, "body");
  ASSERT_EQ(body.V.rows(), 5);  // vertices 2..6 of the file
  for (int v = 0; v < 5; ++v) EXPECT_EQ(body.V(v, 0), v + 1);
  Triangles expected(4, 3);
  expected << 0, 2, 4, 0, 4, 3,  //
      4, 2, 0,                   //
      1, 4, 2;
  EXPECT_EQ(body.F, expected);

  const Mesh arms = ReadObjGroup(path, "arms");
  EXPECT_EQ(arms.F.rows(), 3);
  const Mesh other = ReadObjGroup(path, "Other");
  ASSERT_EQ(other.V.rows(), 5);  // "g body" after "o Other" stays in Other
  EXPECT_EQ(other.F.rows(), 2);
  EXPECT_EQ(other.V(2, 0), 3);
  EXPECT_EQ(ReadObj(path).F.rows(), 6);
}

TEST_F(MeshIoTest, ReadObjGroupMissingListsAvailableGroups) {
  const fs::path path = Write("groups.obj",
                              "v 0 0 0\nv 1 0 0\nv 0 1 0\ng head\nf 1 2 3\n"
                              "g body\nf 1 3 2\n");
  const std::string message = InputErrorOf([&] { ReadObjGroup(path, "legs"); });
  EXPECT_THAT(message, HasSubstr("groups.obj"));
  EXPECT_THAT(message, HasSubstr("'legs'"));
  EXPECT_THAT(message, HasSubstr("head, body"));
}

// --- PLY errors ------------------------------------------------------------

const char kAsciiHeader[] =
    "ply\nformat ascii 1.0\nelement vertex 3\n"
    "property float x\nproperty float y\nproperty float z\n"
    "element face 1\nproperty list uchar int vertex_indices\nend_header\n";

TEST_F(MeshIoTest, PlyNotPlyRejected) {
  const fs::path path = Write("text.ply", "hello\n");
  EXPECT_THAT(InputErrorOf([&] { ReadPly(path); }), HasSubstr("text.ply: line 1"));
}

TEST_F(MeshIoTest, PlyBigEndianRejected) {
  const fs::path path = Write("big.ply",
                              "ply\nformat binary_big_endian 1.0\nelement vertex 0\n"
                              "property float x\nproperty float y\nproperty float z\nend_header\n");
  const std::string message = InputErrorOf([&] { ReadPly(path); });
  EXPECT_THAT(message, HasSubstr("big.ply: line 2"));
  EXPECT_THAT(message, HasSubstr("big-endian"));
}

TEST_F(MeshIoTest, PlyHeaderErrorsNameLine) {
  const fs::path type = Write("type.ply",
                              "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                              "property quad y\nend_header\n");
  EXPECT_THAT(InputErrorOf([&] { ReadPly(type); }), HasSubstr("type.ply: line 5"));
  const fs::path no_z = Write("noz.ply",
                              "ply\nformat ascii 1.0\ncomment hi\nelement vertex 1\n"
                              "property float x\nproperty float y\nend_header\n0 0\n");
  const std::string message = InputErrorOf([&] { ReadPly(no_z); });
  EXPECT_THAT(message, HasSubstr("noz.ply: line 4"));
  EXPECT_THAT(message, HasSubstr("'z'"));
  const fs::path list = Write("list.ply",
                              "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                              "property float y\nproperty float z\n"
                              "property list uchar float weights\nend_header\n");
  EXPECT_THAT(InputErrorOf([&] { ReadPly(list); }), HasSubstr("list.ply: line 7"));
  const fs::path count = Write("count.ply", "ply\nformat ascii 1.0\nelement vertex -3\n");
  EXPECT_THAT(InputErrorOf([&] { ReadPly(count); }), HasSubstr("count.ply: line 3"));
  const fs::path unended = Write("unended.ply", "ply\nformat ascii 1.0\nelement vertex 3\n");
  EXPECT_THAT(InputErrorOf([&] { ReadPly(unended); }), HasSubstr("end_header"));
}

TEST_F(MeshIoTest, PlyAsciiNonNumericNamesLineAndElement) {
  const fs::path path =
      Write("nan.ply", std::string(kAsciiHeader) + "0 0 0\n1 0 zz\n0 1 0\n3 0 1 2\n");
  const std::string message = InputErrorOf([&] { ReadPly(path); });
  EXPECT_THAT(message, HasSubstr("nan.ply: line 11 (vertex 1)"));
  EXPECT_THAT(message, HasSubstr("'zz'"));
}

TEST_F(MeshIoTest, PlyAsciiTruncatedNamesElement) {
  const fs::path path = Write("trunc.ply", std::string(kAsciiHeader) + "0 0 0\n1 0 0\n");
  const std::string message = InputErrorOf([&] { ReadPly(path); });
  EXPECT_THAT(message, HasSubstr("trunc.ply"));
  EXPECT_THAT(message, HasSubstr("end of file"));
  EXPECT_THAT(message, HasSubstr("vertex 2"));
}

TEST_F(MeshIoTest, PlyAsciiIndexOutOfRangeAndBadCounts) {
  const fs::path range =
      Write("range.ply", std::string(kAsciiHeader) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
  std::string message = InputErrorOf([&] { ReadPly(range); });
  EXPECT_THAT(message, HasSubstr("range.ply: line 13 (face 0)"));
  EXPECT_THAT(message, HasSubstr("out of range"));
  const fs::path negative =
      Write("neg.ply", std::string(kAsciiHeader) + "0 0 0\n1 0 0\n0 1 0\n-3 0 1 3\n");
  EXPECT_THAT(InputErrorOf([&] { ReadPly(negative); }), HasSubstr("neg.ply: line 13 (face 0)"));
  const fs::path two = Write("two.ply", std::string(kAsciiHeader) + "0 0 0\n1 0 0\n0 1 0\n2 0 1\n");
  EXPECT_THAT(InputErrorOf([&] { ReadPly(two); }), HasSubstr("two.ply: line 13 (face 0)"));
  const fs::path few =
      Write("few.ply", std::string(kAsciiHeader) + "0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n");
  EXPECT_THAT(InputErrorOf([&] { ReadPly(few); }), HasSubstr("few.ply: line 13 (face 0)"));
  const fs::path extra =
      Write("extra.ply", std::string(kAsciiHeader) + "0 0 0 7\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_THAT(InputErrorOf([&] { ReadPly(extra); }), HasSubstr("extra.ply: line 10 (vertex 0)"));
}

TEST_F(MeshIoTest, PlyAsciiSkipsExtraPropertiesAndElements) {
  const fs::path path = Write("extra.ply",
                              "ply\nformat ascii 1.0\ncomment colours and normals\n"
                              "element vertex 3\n"
                              "property double nx\nproperty float x\nproperty float ny\n"
                              "property float y\nproperty float z\nproperty float nz\n"
                              "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                              "element edge 1\nproperty int vertex1\nproperty int vertex2\n"
                              "element face 2\nproperty int flags\n"
                              "property list uchar float texcoord\n"
                              "property list int uint vertex_index\n"
                              "end_header\n"
                              "9 0.5 9 1.5 2.5 9 255 0 12\n"
                              "9 3 9 4 5 9 1 2 3\n"
                              "\n"
                              "9 6 9 7 8 9 4 5 6\n"
                              "0 1\n"
                              "7 2 0.5 0.25 3 0 1 2\n"
                              "7 0 3 2 1 0\n");
  const Mesh mesh = ReadPly(path);
  ASSERT_EQ(mesh.V.rows(), 3);
  Vertices expected(3, 3);
  expected << 0.5, 1.5, 2.5, 3, 4, 5, 6, 7, 8;
  EXPECT_EQ(mesh.V, expected);
  Triangles faces(2, 3);
  faces << 0, 1, 2, 2, 1, 0;
  EXPECT_EQ(mesh.F, faces);
}

// Little-endian bytes for a hand-built binary PLY.
class Bytes {
 public:
  explicit Bytes(std::string header) : bytes_(std::move(header)) {}
  template <typename T>
  Bytes& Put(T value) {
    static_assert(std::endian::native == std::endian::little);
    char raw[sizeof(T)];
    std::memcpy(raw, &value, sizeof(T));
    bytes_.append(raw, sizeof(T));
    return *this;
  }
  const std::string& str() const { return bytes_; }

 private:
  std::string bytes_;
};

Bytes BinaryWithExtras() {
  Bytes bytes(
      "ply\nformat binary_little_endian 1.0\ncomment extras\n"
      "element vertex 3\n"
      "property float nx\nproperty double x\nproperty double y\nproperty double z\n"
      "property short ny\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
      "element material 2\nproperty list ushort double weights\nproperty char id\n"
      "element face 2\nproperty uint flags\nproperty list uchar float texcoord\n"
      "property list int uint vertex_indices\nproperty float quality\n"
      "end_header\n");
  for (int v = 0; v < 3; ++v) {
    bytes.Put<float>(9).Put<double>(0.1 * v).Put<double>(1.0 / 3 + v).Put<double>(-v);
    bytes.Put<std::int16_t>(-1).Put<std::uint8_t>(255).Put<std::uint8_t>(0).Put<std::uint8_t>(7);
  }
  bytes.Put<std::uint16_t>(2).Put<double>(1).Put<double>(2).Put<std::int8_t>(1);
  bytes.Put<std::uint16_t>(0).Put<std::int8_t>(2);
  bytes.Put<std::uint32_t>(5).Put<std::uint8_t>(2).Put<float>(0.5f).Put<float>(0.5f);
  bytes.Put<std::int32_t>(3).Put<std::uint32_t>(0).Put<std::uint32_t>(1).Put<std::uint32_t>(2);
  bytes.Put<float>(1);
  bytes.Put<std::uint32_t>(5).Put<std::uint8_t>(0);
  bytes.Put<std::int32_t>(4).Put<std::uint32_t>(2).Put<std::uint32_t>(1).Put<std::uint32_t>(0);
  bytes.Put<std::uint32_t>(1).Put<float>(1);
  return bytes;
}

TEST_F(MeshIoTest, PlyBinarySkipsExtraPropertiesAndElements) {
  const fs::path path = Write("extra.ply", BinaryWithExtras().str());
  const Mesh mesh = ReadPly(path);
  ASSERT_EQ(mesh.V.rows(), 3);
  for (int v = 0; v < 3; ++v) {
    EXPECT_EQ(mesh.V(v, 0), 0.1 * v);
    EXPECT_EQ(mesh.V(v, 1), 1.0 / 3 + v);
    EXPECT_EQ(mesh.V(v, 2), -v);
  }
  Triangles faces(3, 3);
  faces << 0, 1, 2, 2, 1, 0, 2, 0, 1;
  EXPECT_EQ(mesh.F, faces);
}

TEST_F(MeshIoTest, PlyBinaryTruncatedNamesElement) {
  const std::string full = BinaryWithExtras().str();
  const std::string header_end = "end_header\n";
  const std::size_t data = full.find(header_end) + header_end.size();
  // Cut inside vertex 1, then inside face 1.
  const fs::path in_vertex = Write("v.ply", full.substr(0, data + 33 + 10));
  std::string message = InputErrorOf([&] { ReadPly(in_vertex); });
  EXPECT_THAT(message, HasSubstr("v.ply: vertex 1"));
  EXPECT_THAT(message, HasSubstr("truncated"));
  const fs::path in_face = Write("f.ply", full.substr(0, full.size() - 6));
  message = InputErrorOf([&] { ReadPly(in_face); });
  EXPECT_THAT(message, HasSubstr("f.ply: face 1"));
  EXPECT_THAT(message, HasSubstr("truncated"));
}

TEST_F(MeshIoTest, PlyBinaryBadCountAndIndexNameFace) {
  const std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\n"
      "property float x\nproperty float y\nproperty float z\n"
      "element face 2\nproperty list char int vertex_indices\nend_header\n";
  Bytes vertices(header);
  for (int i = 0; i < 9; ++i) vertices.Put<float>(static_cast<float>(i));
  Bytes negative = vertices;
  negative.Put<std::int8_t>(3).Put<std::int32_t>(0).Put<std::int32_t>(1).Put<std::int32_t>(2);
  negative.Put<std::int8_t>(-1);
  std::string message = InputErrorOf([&] { ReadPly(Write("neg.ply", negative.str())); });
  EXPECT_THAT(message, HasSubstr("neg.ply: face 1"));
  EXPECT_THAT(message, HasSubstr("count"));
  Bytes range = vertices;
  range.Put<std::int8_t>(3).Put<std::int32_t>(0).Put<std::int32_t>(1).Put<std::int32_t>(2);
  range.Put<std::int8_t>(3).Put<std::int32_t>(0).Put<std::int32_t>(7).Put<std::int32_t>(2);
  message = InputErrorOf([&] { ReadPly(Write("range.ply", range.str())); });
  EXPECT_THAT(message, HasSubstr("range.ply: face 1"));
  EXPECT_THAT(message, HasSubstr("out of range"));
}

TEST_F(MeshIoTest, PlyBinaryFloatCoordinates) {
  Bytes bytes(
      "ply\nformat binary_little_endian 1.0\nelement vertex 1\n"
      "property float32 x\nproperty float32 y\nproperty float32 z\nend_header\n");
  bytes.Put<float>(0.1f).Put<float>(-2.5f).Put<float>(1e-3f);
  const Mesh mesh = ReadPly(Write("f.ply", bytes.str()));
  ASSERT_EQ(mesh.V.rows(), 1);
  EXPECT_EQ(mesh.V(0, 0), static_cast<double>(0.1f));
  EXPECT_EQ(mesh.V(0, 1), -2.5);
  EXPECT_EQ(mesh.V(0, 2), static_cast<double>(1e-3f));
  EXPECT_EQ(mesh.F.rows(), 0);
}

// --- Atomic writes ---------------------------------------------------------

TEST_F(MeshIoTest, WriteLeavesNoTemporaryFiles) {
  const Mesh mesh = AwkwardMesh();
  WriteMesh(dir_ / "a.obj", mesh);
  WriteMesh(dir_ / "a.obj", mesh);  // over an existing file
  WriteMesh(dir_ / "b.ply", mesh, MeshFormat::kPlyAscii);
  WriteMesh(dir_ / "c.ply", mesh, MeshFormat::kPlyBinary);
  EXPECT_THAT(Entries(), ::testing::UnorderedElementsAre("a.obj", "b.ply", "c.ply"));
}

TEST_F(MeshIoTest, WriteIntoMissingFolderFailsCleanly) {
  const std::string message =
      InputErrorOf([&] { WriteMesh(dir_ / "no" / "such" / "m.obj", AwkwardMesh()); });
  EXPECT_THAT(message, HasSubstr("m.obj"));
  EXPECT_TRUE(Entries().empty());
}

TEST_F(MeshIoTest, WriteRejectsBrokenMesh) {
  Mesh mesh = AwkwardMesh();
  mesh.F(0, 0) = 5;
  EXPECT_THROW(WriteMesh(dir_ / "m.obj", mesh), std::invalid_argument);
  EXPECT_TRUE(Entries().empty());
}

// --- Shared real data --------------------------------------------------------

TEST(MeshIoSharedData, DancingGirlScan) {
  const fs::path path = fs::path(SCANIMATE_SHARED_DATA) / "scans" / "DancingGirl.obj";
  if (!fs::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  const Mesh mesh = ReadMesh(path);
  EXPECT_EQ(mesh.V.rows(), 9641);
  EXPECT_EQ(mesh.F.rows(), 19294);
  // First vertex as written in the file.
  EXPECT_EQ(mesh.V(0, 0), -0.341860);
  EXPECT_EQ(mesh.V(0, 2), -0.244712);
}

TEST(MeshIoSharedData, MakeHumanBodyGroup) {
  const fs::path path = fs::path(SCANIMATE_SHARED_DATA) / "makehuman" / "3dobjs" / "base.obj";
  if (!fs::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  const Mesh body = ReadObjGroup(path, "body");
  EXPECT_EQ(body.V.rows(), 13380);
  EXPECT_EQ(body.F.rows(), 26756);
  const Mesh all = ReadObj(path);
  EXPECT_EQ(all.V.rows(), 19158);
  EXPECT_GT(all.F.rows(), body.F.rows());
}

}  // namespace
}  // namespace scanimate
