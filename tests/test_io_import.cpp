// Mesh import (meshquery::import, Assimp): every format keeps every triangle, in file order, degenerate ones
// included, polygons fanned from their first vertex.
#include <doctest/doctest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "meshquery/meshquery.hpp"

namespace {

namespace fs = std::filesystem;

fs::path scratch_dir() {
  const fs::path dir = fs::temp_directory_path() / ("mq_import_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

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
