// load_scene: validates a tree file (header, section table, checksums, mesh, structure; with Validation::full also
// the semantic proof) and only then builds the Scene on the mapped or buffered bytes. Any failure throws before an
// object exists.
#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <exception>
#include <fstream>
#include <functional>
#include <optional>
#include <utility>
#include <vector>

#include "build/executor.hpp"
#include "bvh/bvh_scene.hpp"
#include "kdtree/kdtree_scene.hpp"
#include "io/bvh_validation.hpp"
#include "io/kdtree_validation.hpp"
#include "io/file_bytes.hpp"
#include "io/tree_format.hpp"
#include "io/tree_sections.hpp"
#include "meshquery/io.hpp"

namespace mq {
namespace {

using namespace detail::tree_read;

// Every section's XXH3 checksum, the sections hashed in parallel; the first mismatch in table order is reported.
void check_checksums(std::span<const std::byte> bytes, const FileHeader& h, const Reader& r) {
  if (!verify_checksums) return;
  std::uint64_t sums[tf::max_sections] = {};
  detail::parallel_for(h.section_count, 1, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const SectionEntry& e = h.sections[i];
      sums[i] = tf::checksum(bytes.data() + e.offset, e.count * e.element_bytes);
    }
  });
  for (std::uint32_t i = 0; i < h.section_count; ++i)
    if (sums[i] != h.sections[i].checksum) fail_checksum(h, i, r);
}

// The sections' checksums on one thread, hashed piecewise just ahead of the structural checks that read the same
// bytes (so each byte comes from memory once), then finished and compared by check().
class StreamedChecksums {
 public:
  StreamedChecksums(const detail::FileBytes& file, const FileHeader& h) : file_(file), h_(h) {
    for (std::uint32_t i = 0; i < h.section_count; ++i) {
      const SectionEntry& e = h.sections[i];
      sums_[i].emplace(file.bytes.data() + e.offset, e.count * e.element_bytes);
    }
  }
  /// Makes the section of `kind` valid up to element `end` (all of it by default; file.ensure) and hashes it.
  void advance(SectionKind kind, std::uint64_t end = UINT64_MAX) {
    for (std::uint32_t i = 0; i < h_.section_count; ++i) {
      const SectionEntry& e = h_.sections[i];
      if (e.kind != static_cast<std::uint32_t>(kind)) continue;
      const std::uint64_t bytes = std::min(end, e.count) * e.element_bytes;
      file_.ensure(e.offset + bytes);
      if (verify_checksums) sums_[i]->advance_to(bytes);
    }
  }
  /// Finishes every section; throws for the first mismatch in table order.
  void check(const Reader& r) {
    if (!verify_checksums) return;
    for (std::uint32_t i = 0; i < h_.section_count; ++i)
      if (sums_[i]->digest() != h_.sections[i].checksum) fail_checksum(h_, i, r);
  }

 private:
  const detail::FileBytes& file_;
  const FileHeader& h_;
  std::optional<tf::IncrementalChecksum> sums_[tf::max_sections];
};

template <int W>
Scene make_bvh(std::span<const std::byte> bytes, const FileHeader& h, Mesh mesh, std::shared_ptr<const void> owner,
               const Reader& r, bool parallel, StreamedChecksums* sums) {
  if (h.block_width != W) r.fail("block width " + n2s(h.block_width) + " != node width " + n2s(W));
  const auto nodes = require_section<detail::WideNode<W>>(bytes, h, SectionKind::bvh_nodes, r);
  const auto blocks = require_section<detail::TriangleBlock<W>>(bytes, h, SectionKind::bvh_blocks, r);
  std::function<void(std::size_t)> before_blocks;
  if (sums != nullptr) {
    sums->advance(SectionKind::bvh_nodes);
    before_blocks = [sums](std::size_t end) { sums->advance(SectionKind::bvh_blocks, end); };
  }
  detail::validate_bvh<W>(mesh, nodes, blocks, r.name, parallel, before_blocks);
  detail::BvhArrays<W> arrays{nodes, blocks, std::move(owner), options_of(h), h.build_seconds};
  return Scene(std::make_shared<const detail::BvhScene<W>>(std::move(mesh), std::move(arrays)));
}

// KD-tree: KdTreeScene's constructor checks child indices, leaf ranges, prim ids and depth; here the root box must
// also contain every finite triangle, every finite triangle must be referenced by some leaf, and every leaf must
// list every triangle that overlaps its cell (validate_kdtree_coverage).
Scene make_kdtree(std::span<const std::byte> bytes, const FileHeader& h, Mesh mesh, std::shared_ptr<const void> owner,
                  const Reader& r) {
  if (h.section_count != 5) r.fail("kdtree tree file needs exactly 5 sections, has " + n2s(h.section_count));
  const auto nodes = require_section<detail::KdNode>(bytes, h, SectionKind::kd_nodes, r);
  const auto prims = require_section<std::uint32_t>(bytes, h, SectionKind::kd_prims, r);
  const auto bounds = require_section<Aabb>(bytes, h, SectionKind::kd_bounds, r);
  if (bounds.size() != 1) r.fail("section kd_bounds must hold exactly one box");
  const Aabb box = bounds[0];
  std::vector<std::uint8_t> referenced(mesh.triangle_count(), 0);
  for (std::uint32_t p : prims)
    if (p < referenced.size()) referenced[p] = 1;
  for (std::size_t p = 0; p < mesh.triangle_count(); ++p) {
    if (!mesh.is_finite_triangle(p)) continue;
    if (!referenced[p]) r.fail("invalid KD-tree: finite triangle " + n2s(p) + " is in no leaf");
    const Triangle t = mesh.triangle(p);
    for (const Vec3& v : {t.v0, t.v1, t.v2})
      if (!(box.lo.x <= v.x && box.lo.y <= v.y && box.lo.z <= v.z && v.x <= box.hi.x && v.y <= box.hi.y &&
            v.z <= box.hi.z))
        r.fail("invalid KD-tree: the root box does not contain triangle " + n2s(p));
  }
  detail::KdTreeArrays arrays{nodes, prims, box, std::move(owner), options_of(h), h.build_seconds};
  std::shared_ptr<const detail::KdTreeScene> scene;
  try {
    scene = std::make_shared<const detail::KdTreeScene>(std::move(mesh), std::move(arrays));
  } catch (const Error& e) {
    r.fail(std::string("invalid KD-tree: ") + e.what());
  }
  detail::validate_kdtree_coverage(scene->mesh(), scene->arrays(), r.name);
  return Scene(std::move(scene));
}

// The mesh and the structure on top of it, every index, range and id checked (the checksums separately, or, with
// `sums`, hashed piecewise just ahead of these checks).
Scene make_scene(const detail::FileBytes& file, const FileHeader& h, const Reader& r, bool parallel,
                 StreamedChecksums* sums = nullptr) {
  const std::span<const std::byte> bytes = file.bytes;
  const auto positions = require_section<Vec3>(bytes, h, SectionKind::positions, r);
  const auto indices = require_section<std::uint32_t>(bytes, h, SectionKind::indices, r);
  if (sums != nullptr) sums->advance(SectionKind::positions), sums->advance(SectionKind::indices);
  if (positions.size() != h.vertex_count || indices.size() / 3 != h.triangle_count || indices.size() % 3 != 0)
    r.fail("mesh sections disagree with the header's vertex/triangle counts");
  Mesh mesh;
  try {
    mesh = Mesh::borrow(file.owner, positions, indices);
  } catch (const Error& e) {
    r.fail(std::string("section indices: ") + e.what());
  }
  // The stored triangle hash identifies the source geometry (info, matching a tree to a mesh file); it is not
  // recomputed here: the positions and indices checksums already guarantee the mesh bytes.

  const Structure s = static_cast<Structure>(h.structure);
  if (s != Structure::bvh) file.ensure(bytes.size());  // read all (the BVH path fetches as it goes)
  if (s == Structure::kdtree) return make_kdtree(bytes, h, std::move(mesh), file.owner, r);
  if (s != Structure::bvh) {
    if (h.section_count != 2) r.fail(std::string(to_string(s)) + " tree file with extra sections");
    BuildOptions o = options_of(h);
    o.structure = s;
    return s == Structure::naive ? Scene(detail::make_naive_scene(std::move(mesh), o))
                                 : Scene(detail::make_bbox_scene(std::move(mesh), o));
  }
  if (h.section_count != 4) r.fail("bvh tree file needs exactly 4 sections, has " + n2s(h.section_count));
  if (h.node_width == 4) return make_bvh<4>(bytes, h, std::move(mesh), file.owner, r, parallel, sums);
  if (h.node_width == 8) return make_bvh<8>(bytes, h, std::move(mesh), file.owner, r, parallel, sums);
  r.fail("unsupported node width " + n2s(h.node_width));
}

// Header, table and padding first (cheap, and they make every section access safe), then the checksums and the
// structural validation: one after the other on one thread, side by side on more. The structural checks are safe
// on damaged bytes (fuzzing runs them without checksums), and a checksum failure is reported in preference to a
// structural one, so the error is the same for every thread count.
Scene parse(const detail::FileBytes& file, const std::string& name, Validation validation, int threads) {
  const Reader r{name};
  const std::span<const std::byte> bytes = file.bytes;
  file.ensure(sizeof(FileHeader));
  const FileHeader h = check_header(bytes, bytes.size(), r);
  check_table(bytes, h, r);
  return detail::with_threads(threads, [&] {
    if (validation == Validation::integrity) return detail::tree_read::parse_integrity(file, h, r, threads);
    if (detail::resolve_threads(threads) == 1) {
      // One pass over the bytes: each piece is read (memory mode), hashed and checked in turn while it is in
      // cache. Errors are reported in the same order of preference as on more threads: padding, then checksums,
      // then structure (a structural error waits until the other two are known).
      StreamedChecksums sums(file, h);
      std::optional<Scene> scene;
      std::exception_ptr structure_error;
      try {
        scene = make_scene(file, h, r, false, &sums);
      } catch (const Error&) {
        structure_error = std::current_exception();
      }
      file.ensure(bytes.size());
      check_padding(bytes, h, r);
      sums.check(r);
      if (structure_error) std::rethrow_exception(structure_error);
      return std::move(*scene);
    }
    file.ensure_all();
    check_padding(bytes, h, r);
    std::exception_ptr checksum_error, structure_error;
    std::optional<Scene> scene;
    detail::parallel_invoke(
        [&] {
          try {
            check_checksums(bytes, h, r);
          } catch (...) {
            checksum_error = std::current_exception();
          }
        },
        [&] {
          try {
            scene = make_scene(file, h, r, true);
          } catch (...) {
            structure_error = std::current_exception();
          }
        });
    if (checksum_error) std::rethrow_exception(checksum_error);
    if (structure_error) std::rethrow_exception(structure_error);
    return std::move(*scene);
  });
}

}  // namespace

Scene load_scene(const std::string& path, const LoadOptions& options) {
  const detail::FileBytes file = options.mode == LoadMode::mmap ? detail::map_file(path) : detail::read_file(path);
  return parse(file, path, options.validation, options.threads);
}

Scene load_scene(const std::string& path, LoadMode mode, int threads) {
  return load_scene(path, LoadOptions{.mode = mode, .validation = Validation::integrity, .threads = threads});
}

Scene load_scene_from_memory(std::span<const std::byte> bytes, const std::string& name, const LoadOptions& options) {
  return parse(detail::copy_to_aligned(bytes), name, options.validation, options.threads);
}

Scene load_scene_from_memory(std::span<const std::byte> bytes, const std::string& name, int threads) {
  return load_scene_from_memory(bytes, name, LoadOptions{.validation = Validation::integrity, .threads = threads});
}

const char* to_string(Validation v) { return v == Validation::full ? "full" : "integrity"; }

TreeFileInfo read_tree_info(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open");
  std::byte head[sizeof(FileHeader)];
  in.read(reinterpret_cast<char*>(head), sizeof(head));
  const auto got = static_cast<std::size_t>(in.gcount());
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw Error(path + ": cannot stat");
  const FileHeader h = check_header(std::span<const std::byte>(head, got), static_cast<std::uint64_t>(st.st_size),
                                    Reader{path});
  TreeFileInfo info;
  info.version = h.version;
  info.structure = static_cast<Structure>(h.structure);
  info.width = h.node_width == 0 ? 1 : h.node_width;
  info.triangles = h.triangle_count;
  info.vertices = h.vertex_count;
  for (std::uint32_t i = 0; i < h.section_count; ++i) {
    if (h.sections[i].kind == static_cast<std::uint32_t>(SectionKind::bvh_nodes) ||
        h.sections[i].kind == static_cast<std::uint32_t>(SectionKind::kd_nodes))
      info.nodes = h.sections[i].count;
    if (h.sections[i].kind == static_cast<std::uint32_t>(SectionKind::bvh_blocks)) info.blocks = h.sections[i].count;
  }
  info.file_bytes = h.file_bytes;
  info.triangle_hash = h.triangle_hash;
  info.options = options_of(h);
  info.options.threads = 0;
  info.build_seconds = h.build_seconds;
  return info;
}

bool is_tree_file(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return false;
  unsigned char head[sizeof(tf::magic)];
  const std::size_t got = std::fread(head, 1, sizeof(head), f);
  std::fclose(f);
  return got == sizeof(head) && std::memcmp(head, tf::magic, sizeof(head)) == 0;
}

}  // namespace mq
