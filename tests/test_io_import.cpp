// Mesh import (meshquery::import, Assimp): every format keeps every triangle, in file order, degenerate ones
// included, polygons fanned from their first vertex.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "io/import/ply_reader.hpp"
#include "meshquery/meshquery.hpp"
#include "support/scratch.hpp"

namespace {

namespace fs = std::filesystem;

fs::path scratch_dir() { return mq::test::scratch_dir(); }

fs::path write_file(const std::string& name, const std::string& bytes) {
  const fs::path p = scratch_dir() / name;
  std::ofstream(p, std::ios::binary) << bytes;
  return p;
}

// The expected triangles of every test file: a quad (0,1,2,3) fanned into (0,1,2), (0,2,3); the degenerate
// triangle (0,0,1); the triangle (1,4,2).
const mq::Vec3 kVerts[5] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {2, 2, 2}};
const int kTris[4][3] = {{0, 1, 2}, {0, 2, 3}, {0, 0, 1}, {1, 4, 2}};

void check_expected(const mq::Mesh& m, int first = 0) {
  REQUIRE(m.triangle_count() == 4 - first);
  for (int t = first; t < 4; ++t) {
    const mq::Triangle tri = m.triangle(t - first);
    CHECK(tri.v0 == kVerts[kTris[t][0]]);
    CHECK(tri.v1 == kVerts[kTris[t][1]]);
    CHECK(tri.v2 == kVerts[kTris[t][2]]);
  }
}

const char* kVertexLines = "0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 2 2\n";

std::string stl_ascii() {
  std::string s = "solid t\n";
  for (int t = 0; t < 4; ++t) {
    s += "facet normal 0 0 1\nouter loop\n";
    for (int c = 0; c < 3; ++c) {
      const mq::Vec3 v = kVerts[kTris[t][c]];
      s += "vertex " + std::to_string(v.x) + " " + std::to_string(v.y) + " " + std::to_string(v.z) + "\n";
    }
    s += "endloop\nendfacet\n";
  }
  return s + "endsolid t\n";
}

std::string stl_binary() {
  std::string s(80, ' ');
  const std::uint32_t n = 4;
  s.append(reinterpret_cast<const char*>(&n), 4);
  for (int t = 0; t < 4; ++t) {
    float rec[12] = {0, 0, 1};
    for (int c = 0; c < 3; ++c) {
      const mq::Vec3 v = kVerts[kTris[t][c]];
      rec[3 + 3 * c] = v.x, rec[4 + 3 * c] = v.y, rec[5 + 3 * c] = v.z;
    }
    s.append(reinterpret_cast<const char*>(rec), sizeof(rec));
    s.append(2, '\0');
  }
  return s;
}

std::string base64(const std::string& in) {
  static const char* abc = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = (unsigned char)in[i] << 16 | (unsigned char)in[i + 1] << 8 | (unsigned char)in[i + 2];
    out += {abc[v >> 18], abc[(v >> 12) & 63], abc[(v >> 6) & 63], abc[v & 63]};
  }
  if (i + 1 == in.size()) {
    const unsigned v = (unsigned char)in[i] << 16;
    out += {abc[v >> 18], abc[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    const unsigned v = (unsigned char)in[i] << 16 | (unsigned char)in[i + 1] << 8;
    out += {abc[v >> 18], abc[(v >> 12) & 63], abc[(v >> 6) & 63], '='};
  }
  return out;
}

// glTF 2.0 with an embedded buffer: 5 positions + the 4 triangles as uint32 indices (glTF has no polygons).
std::string gltf() {
  std::string buffer(reinterpret_cast<const char*>(kVerts), sizeof(kVerts));
  for (int t = 0; t < 4; ++t)
    for (int c = 0; c < 3; ++c) {
      const std::uint32_t idx = static_cast<std::uint32_t>(kTris[t][c]);
      buffer.append(reinterpret_cast<const char*>(&idx), 4);
    }
  return R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1,"mode":4}]}],
"buffers":[{"byteLength":108,"uri":"data:application/octet-stream;base64,)" +
         base64(buffer) + R"("}],
"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":60},{"buffer":0,"byteOffset":60,"byteLength":48}],
"accessors":[{"bufferView":0,"componentType":5126,"count":5,"type":"VEC3","min":[0,0,0],"max":[2,2,2]},
{"bufferView":1,"componentType":5125,"count":12,"type":"SCALAR"}]})";
}

}  // namespace

TEST_CASE("import: OFF keeps the quad (fanned), the degenerate triangle and the order") {
  check_expected(mq::import_mesh(write_file("q.off", std::string("OFF\n5 3 0\n") + kVertexLines +
                                                         "4 0 1 2 3\n3 0 0 1\n3 1 4 2\n")));
}

TEST_CASE("import: OBJ keeps the quad (fanned), the degenerate triangle and the order") {
  std::string obj;
  for (const mq::Vec3& v : kVerts) obj += "v " + std::to_string(v.x) + " " + std::to_string(v.y) + " " +
                                          std::to_string(v.z) + "\n";
  check_expected(mq::import_mesh(write_file("q.obj", obj + "f 1 2 3 4\nf 1 1 2\nf 2 5 3\n")));
}

TEST_CASE("import: PLY (ascii) keeps the quad (fanned), the degenerate triangle and the order") {
  const std::string ply = std::string("ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n"
                                      "property float z\nelement face 3\nproperty list uchar int vertex_indices\n"
                                      "end_header\n") +
                          kVertexLines + "4 0 1 2 3\n3 0 0 1\n3 1 4 2\n";
  check_expected(mq::import_mesh(write_file("q.ply", ply)));
}

TEST_CASE("import: STL ascii and binary keep the degenerate triangle and the order") {
  check_expected(mq::import_mesh(write_file("a.stl", stl_ascii())));
  check_expected(mq::import_mesh(write_file("b.stl", stl_binary())));
}

TEST_CASE("import: glTF with an embedded buffer") {
  check_expected(mq::import_mesh(write_file("q.gltf", gltf())));
}

TEST_CASE("import: several OBJ objects are concatenated in file order") {
  const std::string obj = std::string("o first\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n") +
                          "o second\nv 5 0 0\nv 6 0 0\nv 5 1 0\nv 6 1 0\nf 4 5 7 6\n";
  const mq::Mesh m = mq::import_mesh(write_file("two.obj", obj));
  REQUIRE(m.triangle_count() == 3);
  CHECK(m.triangle(0).v1 == mq::Vec3{1, 0, 0});
  CHECK(m.triangle(1).v0 == mq::Vec3{5, 0, 0});
  CHECK(m.triangle(2).v2 == mq::Vec3{5, 1, 0});
}

TEST_CASE("import: OBJ faces keep file order across material switches") {
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 5 5\nusemtl a\nf 1 2 3\nusemtl b\nf 1 2 4\nusemtl a\nf 2 3 4\n";
  const mq::Mesh m = mq::import_mesh(write_file("mat.obj", obj));
  REQUIRE(m.triangle_count() == 3);
  CHECK(m.triangle(0).v2 == mq::Vec3{0, 1, 0});
  CHECK(m.triangle(1).v2 == mq::Vec3{5, 5, 5});
  CHECK(m.triangle(2).v0 == mq::Vec3{1, 0, 0});
}

TEST_CASE("import: polygons with many corners are fanned (OFF, OBJ, PLY)") {
  std::string off = "OFF\n12 1 0\n", obj, ply = "ply\nformat ascii 1.0\nelement vertex 12\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  std::string face = "12";
  for (int i = 0; i < 12; ++i) {
    const std::string v = std::to_string(i) + " " + std::to_string(i * i) + " 0\n";
    off += v, ply += v;
    obj.append("v ").append(v);
    face.append(" ").append(std::to_string(i));
  }
  std::string obj_face = "f";
  for (int i = 1; i <= 12; ++i) obj_face.append(" ").append(std::to_string(i));
  for (const mq::Mesh& m : {mq::import_mesh(write_file("big.off", off + face + "\n")),
                            mq::import_mesh(write_file("big.ply", ply + face + "\n")),
                            mq::import_mesh(write_file("big.obj", obj + obj_face + "\n"))}) {
    REQUIRE(m.triangle_count() == 10);
    for (int t = 0; t < 10; ++t) {
      CHECK(m.triangle(t).v0 == mq::Vec3{0, 0, 0});
      CHECK(m.triangle(t).v1 == mq::Vec3{float(t + 1), float((t + 1) * (t + 1)), 0});
      CHECK(m.triangle(t).v2 == mq::Vec3{float(t + 2), float((t + 2) * (t + 2)), 0});
    }
  }
}

TEST_CASE("import: OFF comments, colours and header-less files") {
  check_expected(mq::import_mesh(write_file("c.off", std::string("COFF # colours\n# a comment\n5 3 0\n") +
      "0 0 0 255 0 0 255\n1 0 0 1 1 1 1\n1 1 0 0 0 0 0\n0 1 0 1 2 3 4\n2 2 2 9 9 9 9\n" +
      "4 0 1 2 3 0.5 0.5 0.5\n3 0 0 1\n3 1 4 2 # end\n")));
  check_expected(mq::import_mesh(write_file("nohead.off", std::string("5 3 0\n") + kVertexLines +
                                                              "4 0 1 2 3\n3 0 0 1\n3 1 4 2\n")));
}

TEST_CASE("import: bad files give an mq::Error naming the file") {
  const fs::path missing = scratch_dir() / "missing.obj";
  CHECK_THROWS_WITH_AS(mq::import_mesh(missing.string()), doctest::Contains("missing.obj"), mq::Error);
  CHECK_THROWS_AS(mq::import_mesh(write_file("empty.obj", "").string()), mq::Error);
  CHECK_THROWS_AS(mq::import_mesh(write_file("garbage.ply", "ply\nthis is not a ply file\n").string()), mq::Error);
  CHECK_THROWS_WITH_AS(mq::import_mesh(write_file("bad_index.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n").string()),
                       doctest::Contains("line 6"), mq::Error);
  CHECK_THROWS_AS(mq::import_mesh(write_file("short.off", "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n").string()),
                  mq::Error);
  CHECK_THROWS_AS(mq::import_mesh(write_file("badnum.off", "OFF\n3 1 0\n0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n").string()),
                  mq::Error);
  CHECK_THROWS_AS(mq::import_mesh(write_file("bad_index.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n").string()), mq::Error);
  CHECK_THROWS_AS(mq::import_mesh(write_file("bad_index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").string()),
                  mq::Error);
  CHECK_THROWS_AS(mq::import_mesh(write_file("points.obj", "v 0 0 0\nv 1 0 0\np 1\np 2\n").string()), mq::Error);
  CHECK_THROWS_AS(mq::import_mesh(scratch_dir().string()), mq::Error);
}

// ---- PLY (our own reader, io/import/ply_reader.hpp): fixtures written here in every format and type ----

namespace {

// One PLY value of the named type: ascii text, or binary bytes in either byte order.
void put_value(std::string& out, const std::string& format, const std::string& type, double v) {
  if (format == "ascii") {
    char text[64];
    if (type == "float" || type == "float32")
      std::snprintf(text, sizeof(text), "%.9g ", v);
    else if (type == "double" || type == "float64")
      std::snprintf(text, sizeof(text), "%.17g ", v);
    else
      std::snprintf(text, sizeof(text), "%lld ", static_cast<long long>(v));
    out += text;
    return;
  }
  unsigned char b[8];
  std::size_t n = 0;
  auto store = [&](auto x) {
    n = sizeof(x);
    std::memcpy(b, &x, n);
  };
  if (type == "char" || type == "int8") store(static_cast<std::int8_t>(v));
  else if (type == "uchar" || type == "uint8") store(static_cast<std::uint8_t>(v));
  else if (type == "short" || type == "int16") store(static_cast<std::int16_t>(v));
  else if (type == "ushort" || type == "uint16") store(static_cast<std::uint16_t>(v));
  else if (type == "int" || type == "int32") store(static_cast<std::int32_t>(v));
  else if (type == "uint" || type == "uint32") store(static_cast<std::uint32_t>(v));
  else if (type == "float" || type == "float32") store(static_cast<float>(v));
  else store(v);
  if (format == "binary_big_endian") std::reverse(b, b + n);
  out.append(reinterpret_cast<const char*>(b), n);
}

struct PlyLayout {
  std::string format = "ascii";
  std::string coordinate = "float";
  std::string count = "uchar";
  std::string index = "int";
  std::string list_name = "vertex_indices";
  bool extras = false;  // comments, extra per-vertex and per-face properties and lists, extra elements
};

std::string ply_file(const PlyLayout& l, const std::vector<mq::Vec3>& verts,
                     const std::vector<std::vector<std::uint32_t>>& faces) {
  const bool ascii = l.format == "ascii";
  std::string s = "ply\nformat " + l.format + " 1.0\n";
  if (l.extras) s += "comment written by test_io_import.cpp\nobj_info nothing\nelement nothing 1000000000000\n";
  s += "element vertex " + std::to_string(verts.size()) + "\n";
  if (l.extras) s += "property double confidence\nproperty list uchar float texture\n";
  s += "property " + l.coordinate + " x\n";
  if (l.extras) s += "property uchar red\n";
  s += "property " + l.coordinate + " y\nproperty " + l.coordinate + " z\n";
  if (l.extras) s += "property short flags\nelement edge 2\nproperty int vertex1\nproperty int vertex2\n";
  s += "element face " + std::to_string(faces.size()) + "\n";
  if (l.extras) s += "property uchar material\n";
  s += "property list " + l.count + " " + l.index + " " + l.list_name + "\n";
  if (l.extras) s += "property list int int neighbours\nproperty float area\n";
  s += "end_header\n";
  for (const mq::Vec3& v : verts) {
    if (l.extras) {
      put_value(s, l.format, "double", 0.5);
      put_value(s, l.format, "uchar", 2), put_value(s, l.format, "float", 0.25), put_value(s, l.format, "float", 4);
    }
    put_value(s, l.format, l.coordinate, v.x);
    if (l.extras) put_value(s, l.format, "uchar", 200);
    put_value(s, l.format, l.coordinate, v.y);
    put_value(s, l.format, l.coordinate, v.z);
    if (l.extras) put_value(s, l.format, "short", -3);
    if (ascii) s += "\n";
  }
  if (l.extras)
    for (int e = 0; e < 2; ++e) {
      put_value(s, l.format, "int", e), put_value(s, l.format, "int", e + 1);
      if (ascii) s += "\n";
    }
  for (const std::vector<std::uint32_t>& f : faces) {
    if (l.extras) put_value(s, l.format, "uchar", 7);
    put_value(s, l.format, l.count, static_cast<double>(f.size()));
    for (std::uint32_t i : f) put_value(s, l.format, l.index, i);
    if (l.extras) {
      put_value(s, l.format, "int", 3);
      for (int k = 0; k < 3; ++k) put_value(s, l.format, "int", -k);
      put_value(s, l.format, "float", 1.5);
    }
    if (ascii) s += "\n";
  }
  return s;
}

// The 5-vertex, 3-face mesh behind check_expected.
const std::vector<std::vector<std::uint32_t>> kFaces = {{0, 1, 2, 3}, {0, 0, 1}, {1, 4, 2}};

std::vector<mq::Vec3> expected_vertices() { return {std::begin(kVerts), std::end(kVerts)}; }

const char* const kFormats[] = {"ascii", "binary_little_endian", "binary_big_endian"};

}  // namespace

TEST_CASE("import: PLY in every format, coordinate type, count type and index type keeps the triangles in order") {
  const char* const coordinates[] = {"char", "uchar", "short", "ushort", "int", "uint", "float", "double",
                                     "int8", "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64"};
  const char* const integers[] = {"char", "uchar", "short", "ushort", "int", "uint",
                                  "int8", "uint8", "int16", "uint16", "int32", "uint32"};
  for (const char* format : kFormats) {
    CAPTURE(format);
    for (const char* coordinate : coordinates) {
      CAPTURE(coordinate);
      const PlyLayout l{.format = format, .coordinate = coordinate};
      check_expected(mq::import_mesh(write_file("t.ply", ply_file(l, expected_vertices(), kFaces)).string()));
    }
    for (const char* count : integers)
      for (const char* index : integers) {
        CAPTURE(count);
        CAPTURE(index);
        const PlyLayout l{.format = format, .count = count, .index = index};
        check_expected(mq::import_mesh(write_file("t.ply", ply_file(l, expected_vertices(), kFaces)).string()));
      }
    for (bool extras : {false, true}) {
      CAPTURE(extras);
      const PlyLayout l{.format = format, .list_name = "vertex_index", .extras = extras};
      check_expected(mq::import_mesh(write_file("t.ply", ply_file(l, expected_vertices(), kFaces)).string()));
    }
  }
}

TEST_CASE("import: a PLY mesh equals the OFF and OBJ of the same mesh, triangle by triangle") {
  // Random float coordinates (exact in float; 9 significant digits in the text formats), polygons of 1 to 7
  // corners with repeated corners, so fanning, skipped faces and degenerate triangles are all compared.
  std::uint64_t state = 12345;
  auto next = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<std::uint32_t>(state >> 33);
  };
  std::vector<mq::Vec3> verts(300);
  for (mq::Vec3& v : verts)
    v = {float(next() % 2000000) * 1e-3f - 1000.0f, std::ldexp(float(next() % 100000), -12), float(next()) * 1e-7f};
  std::vector<std::vector<std::uint32_t>> faces(500);
  for (auto& f : faces) {
    f.resize(1 + next() % 7);
    for (std::uint32_t& i : f) i = next() % (next() % 8 == 0 ? 4 : 300);
  }
  char text[128];
  std::string off = "OFF\n" + std::to_string(verts.size()) + " " + std::to_string(faces.size()) + " 0\n", obj;
  for (const mq::Vec3& v : verts) {
    std::snprintf(text, sizeof(text), "%.9g %.9g %.9g\n", v.x, v.y, v.z);
    off += text, obj += std::string("v ") + text;
  }
  for (const auto& f : faces) {
    off += std::to_string(f.size());
    // append, not " " + std::to_string: GCC 12 warns -Wrestrict on that (a false positive)
    for (std::uint32_t i : f) off.append(" ").append(std::to_string(i));
    off += "\n";
    if (f.size() < 3) continue;  // OBJ lines and points are not triangles either way
    obj += "f";
    for (std::uint32_t i : f) obj.append(" ").append(std::to_string(i + 1));
    obj += "\n";
  }
  const mq::Mesh from_off = mq::import_mesh(write_file("r.off", off).string());
  const mq::Mesh from_obj = mq::import_mesh(write_file("r.obj", obj).string());
  REQUIRE(from_off.triangle_count() > 500);
  auto same = [](const mq::Mesh& a, const mq::Mesh& b) {
    REQUIRE(a.triangle_count() == b.triangle_count());
    for (std::size_t t = 0; t < a.triangle_count(); ++t) {
      CAPTURE(t);
      const mq::Triangle x = a.triangle(t), y = b.triangle(t);
      REQUIRE((x.v0 == y.v0 && x.v1 == y.v1 && x.v2 == y.v2));
    }
  };
  same(from_off, from_obj);
  for (const char* format : kFormats)
    for (const char* coordinate : {"float", "double"}) {
      CAPTURE(format);
      CAPTURE(coordinate);
      const PlyLayout l{.format = format, .coordinate = coordinate, .index = "uint", .extras = true};
      same(from_off, mq::import_mesh(write_file("r.ply", ply_file(l, verts, faces)).string()));
    }
}

TEST_CASE("import: PLY found by its magic whatever the extension, and its own errors for .ply files") {
  const std::string ply = ply_file({.format = "binary_big_endian"}, expected_vertices(), kFaces);
  check_expected(mq::import_mesh(write_file("mesh.data", ply).string()));
  check_expected(mq::import_mesh(write_file("MESH.PLY", ply).string()));
  CHECK_THROWS_WITH_AS(mq::import_mesh(write_file("hidden_ply.xyz", " ply\n" + ply.substr(4)).string()),
                       doctest::Contains("hidden_ply.xyz"), mq::Error);
}

TEST_CASE("import: PLY non-finite and huge coordinates keep their triangles, which are then skipped") {
  std::vector<mq::Vec3> verts = expected_vertices();
  verts[4] = {std::numeric_limits<float>::quiet_NaN(), 1e30f, 0};
  for (const char* format : kFormats) {
    CAPTURE(format);
    std::string file = ply_file({.format = format, .coordinate = "double"}, verts, kFaces);
    const mq::Mesh m = mq::import_mesh(write_file("nan.ply", file).string());
    REQUIRE(m.triangle_count() == 4);
    CHECK(!m.is_finite_triangle(3));
    CHECK(m.is_finite_triangle(0));
  }
  // A double beyond the float range becomes inf (not UB); a float beyond it too.
  const std::string head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty float y\n"
                           "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const mq::Mesh m = mq::import_mesh(write_file("big.ply", head + "1e300 0 0\n0 1e39 0\n0 0 inf\n3 0 1 2\n").string());
  REQUIRE(m.triangle_count() == 1);
  CHECK(m.triangle(0).v0.x == std::numeric_limits<float>::infinity());
  CHECK(m.triangle(0).v1.y == std::numeric_limits<float>::infinity());
  CHECK(!m.is_finite_triangle(0));
}

TEST_CASE("import: bad PLY files give an mq::Error naming the file and where") {
  const std::string head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                           "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const std::string body = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  auto fails_with = [](const std::string& file, const std::string& bytes, const std::string& message) {
    CAPTURE(file);
    std::string what;
    try {
      (void)mq::import_mesh(write_file(file, bytes).string());
    } catch (const mq::Error& e) {
      what = e.what();
    }
    CAPTURE(what);
    CHECK(what.find("/" + file + ": ") != std::string::npos);  // "<path>: <where>: <what>"
    CHECK(what.find(message) != std::string::npos);
  };
  check_expected(mq::import_mesh(write_file("ok.ply", ply_file({}, expected_vertices(), kFaces)).string()));
  fails_with("nomagic.ply", "plx\n" + head.substr(4) + body, "not a PLY file");
  fails_with("noformat.ply", "ply\nelement vertex 3\n", "header line 2: 'element' before the 'format'");
  fails_with("version.ply", "ply\nformat ascii 2.0\nend_header\n", "header line 2: unsupported PLY version");
  fails_with("format.ply", "ply\nformat binary 1.0\nend_header\n", "header line 2: unknown format");
  fails_with("type.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty real x\nend_header\n",
             "header line 4: unknown property type 'real'");
  fails_with("floatcount.ply", "ply\nformat ascii 1.0\nelement face 1\nproperty list float int vertex_indices\n",
             "header line 4: list count type 'float' is not an integer type");
  fails_with("dup.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float x\n",
             "header line 5: duplicate property 'x'");
  fails_with("orphan.ply", "ply\nformat ascii 1.0\nproperty float x\n", "header line 3: 'property' before any");
  fails_with("keyword.ply", "ply\nformat ascii 1.0\nelemnt vertex 1\n", "header line 3: unknown header keyword");
  fails_with("noend.ply", head.substr(0, head.size() - 4), "header line 9: unknown header keyword 'end_hea'");
  fails_with("eof.ply", head.substr(0, head.size() - 11), "no 'end_header' line");
  fails_with("count.ply", "ply\nformat ascii 1.0\nelement vertex -3\n", "header line 3: bad count '-3'");
  fails_with("noz.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n",
             "header line 3: element 'vertex': no 'z' property");
  fails_with("novertex.ply", "ply\nformat ascii 1.0\nend_header\n", "no 'vertex' element");
  fails_with("noface.ply", head.substr(0, head.find("element face")) + "end_header\n0 0 0\n1 0 0\n0 1 0\n",
             "no 'face' element");
  fails_with("floatidx.ply", "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
             "property float z\nelement face 0\nproperty list uchar float vertex_indices\nend_header\n",
             "header line 7: element 'face': 'vertex_indices' is not a list of integers");
  fails_with("badnum.ply", head + "0 0 0\n1 C 0\n0 1 0\n3 0 1 2\n",
             "line 11: element 'vertex' row 1, property 'y': bad float value 'C'");
  fails_with("range.ply", head + body.substr(0, 18) + "3 0 1 3\n",
             "line 13: element 'face' row 0, property 'vertex_indices': corner 2: vertex index 3 out of range");
  fails_with("negative.ply", head + body.substr(0, 18) + "3 0 -1 2\n", "corner 1: vertex index -1 out of range");
  fails_with("uchar.ply", head + body.substr(0, 18) + "256 0 1 2\n", "value 256 out of range for type uchar");
  fails_with("short.ply", head + body.substr(0, 18) + "3 0 1\n", "line 14: element 'face' row 0");
  fails_with("short.ply", head + body.substr(0, 18) + "3 0 1\n", "unexpected end of file");
  fails_with("points.ply", head + body.substr(0, 18) + "2 0 1\n", "the file contains no triangles");
  // Counts larger than the file could hold are rejected before anything is allocated.
  fails_with("huge.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
             "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
             "end_header\n" + std::string(40, '\0'),
             "element 'vertex': 4000000000 rows declared, more than the rest of the file");
  fails_with("hugeascii.ply", "ply\nformat ascii 1.0\nelement vertex 18446744073709551615\nproperty float x\n"
             "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
             "end_header\n0 0 0\n", "more than 2^32-1 vertices");
  fails_with("hugelist.ply", "ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty uchar x\n"
             "property uchar y\nproperty uchar z\nelement face 1\nproperty list uint uint vertex_indices\n"
             "end_header\n" + std::string(9, '\0') + "\xff\xff\xff\xff" + std::string(12, '\0'),
             "list of 4294967295 items longer than the rest of the file");
  fails_with("cut.ply", ply_file({.format = "binary_little_endian"}, expected_vertices(), kFaces).substr(0, 260),
             "byte 260: element 'face' row 2, property 'vertex_indices': list of 3 items longer than the rest");
  fails_with("cut2.ply", ply_file({.format = "binary_little_endian"}, expected_vertices(), kFaces).substr(0, 246),
             "byte 246: element 'face' row 1, property 'vertex_indices': unexpected end of file");
}

TEST_CASE("import: every truncation of a binary and an ascii PLY file is a valid mesh or an mq::Error") {
  for (const char* format : {"ascii", "binary_big_endian"}) {
    const std::string full = ply_file({.format = format, .extras = true}, expected_vertices(), kFaces);
    for (std::size_t n = 0; n < full.size(); ++n) {
      CAPTURE(n);
      try {
        const mq::Mesh m = mq::detail::parse_ply(std::string_view(full).substr(0, n), "cut.ply");
        CHECK(m.triangle_count() <= 4);  // an ascii file cut inside the last number still parses
      } catch (const mq::Error& e) {
        CHECK(std::string(e.what()).starts_with("cut.ply: "));
      }
    }
  }
}

TEST_CASE("import: the PLY inputs that hung and leaked in Assimp give clear errors") {
  const fs::path regressions = fs::path(__FILE__).parent_path() / "fuzz_regressions/mesh_import";
  auto without_selector = [&](const char* name, const char* as) {
    std::ifstream in(regressions / name, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    REQUIRE(bytes.size() > 1);
    return write_file(as, bytes.substr(1)).string();
  };
  // The "end_header" line is cut short (Assimp 5.2 read past the end in a loop, forever).
  CHECK_THROWS_WITH_AS(mq::import_mesh(without_selector("ply_assimp_read_loop.ply", "loop.ply")),
                       doctest::Contains("loop.ply: header line 9: unknown header keyword 'end_heade:4}]}],"),
                       mq::Error);
  // A vertex line "1 C 0" (Assimp 5.2 leaked the meshes it was building when it threw).
  CHECK_THROWS_WITH_AS(mq::import_mesh(without_selector("ply_bad_vertex_assimp_leak.ply", "leak.ply")),
                       doctest::Contains("leak.ply: line 11: element 'vertex' row 1, property 'y': bad float value 'C'"),
                       mq::Error);
}

TEST_CASE("import: binary glTF whose lengths point past the file gives a clear error, not a huge allocation") {
  auto import_bytes = [](const char* name, const std::string& bytes) {
    return mq::import_mesh(write_file(name, bytes).string());
  };
  // The fuzzer's input: a 286-byte GLB whose header claims 604 bytes and whose JSON chunk claims 2^31 + 468 (Assimp
  // allocated that much before reading).
  const fs::path regressions = fs::path(__FILE__).parent_path() / "fuzz_regressions/mesh_import";
  std::ifstream in(regressions / "glb_chunk_length_2gib.glb", std::ios::binary);
  const std::string fuzzed((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  REQUIRE(fuzzed.size() > 1);
  CHECK_THROWS_WITH_AS(import_bytes("huge.glb", fuzzed.substr(1)),
                       doctest::Contains("huge.glb: bad binary glTF: header length 604 exceeds the file size 286"),
                       mq::Error);
  // By content, whatever the extension: the header's length, a chunk's length, a cut chunk header, version 1.
  auto le32 = [](std::uint32_t v) {
    return std::string{char(v & 0xFF), char(v >> 8 & 0xFF), char(v >> 16 & 0xFF), char(v >> 24 & 0xFF)};
  };
  const std::string json = R"({"asset":{"version":"2.0"}})";
  const std::string chunk = le32(std::uint32_t(json.size())) + "JSON" + json;
  CHECK_THROWS_WITH_AS(import_bytes("long.bin", "glTF" + le32(2) + le32(1u << 30) + chunk),
                       doctest::Contains("long.bin: bad binary glTF: header length 1073741824 exceeds the file"),
                       mq::Error);
  CHECK_THROWS_WITH_AS(import_bytes("big.glb", "glTF" + le32(2) + le32(20) + le32(1u << 31) + "JSON"),
                       doctest::Contains("big.glb: bad binary glTF: chunk at byte 12 of length 2147483648 exceeds"),
                       mq::Error);
  CHECK_THROWS_WITH_AS(import_bytes("cut.glb", "glTF" + le32(2) + le32(16) + le32(0)),
                       doctest::Contains("cut.glb: bad binary glTF: chunk header at byte 12 cut off"), mq::Error);
  CHECK_THROWS_WITH_AS(import_bytes("v1.glb", "glTF" + le32(1) + le32(20) + le32(99) + le32(0)),
                       doctest::Contains("v1.glb: bad binary glTF: scene length 99 exceeds the file"), mq::Error);
  // Lengths that fit pass the check and reach Assimp (no mesh in this file: Assimp's own error, not ours).
  try {
    (void)import_bytes("fits.glb", "glTF" + le32(2) + le32(std::uint32_t(12 + chunk.size())) + chunk);
  } catch (const mq::Error& e) {
    CHECK(std::string(e.what()).find("bad binary glTF") == std::string::npos);
  }
}
