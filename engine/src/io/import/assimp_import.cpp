// Mesh import through Assimp (libassimp-dev). Lives in the separate target meshquery::import so the engine's link
// interface stays free of Assimp. OFF and PLY files go to our own readers (off_reader.hpp, ply_reader.hpp explain
// why): by extension, and PLY also by its "ply" magic line whatever the extension (Assimp would pick its own PLY
// loader by content).
//
// Order guarantee: primitive ids are the triangles in file order. We therefore ask Assimp for no post-processing
// at all: aiProcess_Triangulate ear-clips polygons and re-picks the fan start of concave quads, JoinVertices /
// FindDegenerates / SortByPType / PreTransformVertices reorder, merge or drop faces. We fan-triangulate each
// polygon from its first vertex ourselves and concatenate aiScene::mMeshes in index order.
#include <assimp/BaseImporter.h>
#include <assimp/Importer.hpp>
#include <assimp/scene.h>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "io/import/imported_mesh.hpp"
#include "io/import/off_reader.hpp"
#include "io/import/ply_reader.hpp"
#include "meshquery/io.hpp"

namespace mq {
namespace {

// World transform of the first node (depth-first, children in order) that references each mesh.
void find_mesh_transforms(const aiNode* node, const aiMatrix4x4& parent, std::vector<aiMatrix4x4>& transform,
                          std::vector<bool>& seen, int depth) {
  if (node == nullptr || depth > 1024) return;
  const aiMatrix4x4 world = parent * node->mTransformation;
  for (unsigned i = 0; i < node->mNumMeshes; ++i) {
    const unsigned m = node->mMeshes[i];
    if (m < seen.size() && !seen[m]) {
      seen[m] = true;
      transform[m] = world;
    }
  }
  for (unsigned c = 0; c < node->mNumChildren; ++c)
    find_mesh_transforms(node->mChildren[c], world, transform, seen, depth + 1);
}

void append_mesh(const std::string& path, unsigned mesh_index, const aiMesh& mesh, const aiMatrix4x4& transform,
                 std::vector<Vec3>& positions, std::vector<std::uint32_t>& indices) {
  const std::size_t base = positions.size();
  if (mesh.mVertices == nullptr && mesh.mNumVertices > 0)
    throw Error(path + ": mesh " + std::to_string(mesh_index) + " has no vertex positions");
  if (base + mesh.mNumVertices > 0xFFFFFFFFull)
    throw Error(path + ": more than 2^32-1 vertices in total");
  for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
    const aiVector3D p = transform * mesh.mVertices[v];
    positions.push_back({p.x, p.y, p.z});
  }
  for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
    const aiFace& face = mesh.mFaces[f];
    if (face.mNumIndices < 3) continue;  // points and lines are not triangles
    for (unsigned k = 0; k < face.mNumIndices; ++k) {
      if (face.mIndices[k] >= mesh.mNumVertices)
        throw Error(path + ": mesh " + std::to_string(mesh_index) + " face " + std::to_string(f) + " corner " +
                    std::to_string(k) + " has vertex index " + std::to_string(face.mIndices[k]) + ", but the mesh has " +
                    std::to_string(mesh.mNumVertices) + " vertices");
    }
    // Fan from the first vertex: (0,1,2), (0,2,3), ...
    for (unsigned k = 1; k + 1 < face.mNumIndices; ++k) {
      indices.push_back(static_cast<std::uint32_t>(base + face.mIndices[0]));
      indices.push_back(static_cast<std::uint32_t>(base + face.mIndices[k]));
      indices.push_back(static_cast<std::uint32_t>(base + face.mIndices[k + 1]));
    }
  }
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw Error(path + ": read failed");
  return bytes;
}

/// Throws when `path` is a binary glTF (GLB, by its "glTF" magic, whatever the extension: Assimp picks its loader
/// by content too) whose header or chunk lengths point past the end of the file. Assimp's GLB loader allocates a
/// chunk's stated length before reading it, so a few hundred bytes claiming a 2 GiB chunk made it ask for 2 GiB
/// (found by fuzz/mesh_import_fuzzer). Version 2: a 12-byte header (magic, version, total length), then chunks of
/// an 8-byte header (length, type) and `length` bytes. Version 1: a 20-byte header whose last two words are the
/// scene's length and format, the scene following. Other versions are left to Assimp, which rejects them.
void check_glb_lengths(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char head[20] = {};
  in.read(reinterpret_cast<char*>(head), sizeof(head));
  const auto got = static_cast<std::size_t>(in.gcount());
  if (got < 4 || std::string_view(reinterpret_cast<const char*>(head), 4) != "glTF") return;
  auto word = [](const unsigned char* b) {  // little-endian uint32, as GLB stores them
    return std::uint64_t(b[0]) | std::uint64_t(b[1]) << 8 | std::uint64_t(b[2]) << 16 | std::uint64_t(b[3]) << 24;
  };
  std::error_code ec;
  const std::uint64_t file_size = std::filesystem::file_size(path, ec);
  if (ec) throw Error(path + ": cannot read its size");
  auto fail = [&](const std::string& what) { throw Error(path + ": bad binary glTF: " + what); };
  if (got < 12) fail("header shorter than 12 bytes");
  const std::uint64_t version = word(head + 4), length = word(head + 8);
  if (length > file_size)
    fail("header length " + std::to_string(length) + " exceeds the file size " + std::to_string(file_size));
  if (version == 1) {
    if (got < 20 || length < 20) fail("version 1 header shorter than 20 bytes");
    if (word(head + 12) > length - 20) fail("scene length " + std::to_string(word(head + 12)) + " exceeds the file");
    return;
  }
  if (version != 2) return;
  for (std::uint64_t at = 12; at < length;) {
    if (length - at < 8) fail("chunk header at byte " + std::to_string(at) + " cut off");
    unsigned char chunk[8];
    in.clear();
    in.seekg(static_cast<std::streamoff>(at));
    in.read(reinterpret_cast<char*>(chunk), sizeof(chunk));
    if (in.gcount() != 8) fail("chunk header at byte " + std::to_string(at) + " unreadable");
    const std::uint64_t chunk_length = word(chunk);
    if (chunk_length > length - at - 8)
      fail("chunk at byte " + std::to_string(at) + " of length " + std::to_string(chunk_length) + " exceeds the file");
    at += 8 + chunk_length;
  }
}

bool starts_with_ply_magic(const std::string& path) {
  char head[5] = {};
  std::ifstream in(path, std::ios::binary);
  in.read(head, sizeof(head));
  const std::string_view h(head, static_cast<std::size_t>(in.gcount()));
  return h.starts_with("ply\n") || h.starts_with("ply\r\n");
}

}  // namespace

Mesh import_mesh(const std::string& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) throw Error(path + ": no such file");
  if (!std::filesystem::is_regular_file(status)) throw Error(path + ": not a regular file");
  if (std::filesystem::file_size(path, ec) == 0 || ec) throw Error(path + ": empty file");
  if (is_tree_file(path)) throw Error(path + ": is a meshquery tree file, not a mesh (load it with load_scene)");

  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".off") return detail::parse_off(read_file(path), path);
  if (ext == ".ply" || starts_with_ply_magic(path)) return detail::parse_ply(read_file(path), path);

  check_glb_lengths(path);
  Assimp::Importer importer;
  // Nothing reaches Assimp's own PLY loader (it can loop forever on a bad header), even a file Assimp would take
  // for PLY by its content: take the loader out of this importer, which then no longer owns it.
  if (Assimp::BaseImporter* assimp_ply = importer.GetImporter(".ply")) {
    importer.UnregisterLoader(assimp_ply);
    delete assimp_ply;
  }
  const aiScene* scene = importer.ReadFile(path, 0u);
  if (scene == nullptr) {
    std::string why = importer.GetErrorString();
    if (why.empty()) why = "unknown reason";
    throw Error(path + ": cannot import mesh: " + why);
  }
  std::vector<aiMatrix4x4> transform(scene->mNumMeshes);
  std::vector<bool> seen(scene->mNumMeshes, false);
  find_mesh_transforms(scene->mRootNode, aiMatrix4x4(), transform, seen, 0);

  std::vector<Vec3> positions;
  std::vector<std::uint32_t> indices;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    if (scene->mMeshes[m] == nullptr) continue;
    append_mesh(path, m, *scene->mMeshes[m], transform[m], positions, indices);
  }
  return detail::imported_mesh(positions, indices, path);
}

}  // namespace mq
