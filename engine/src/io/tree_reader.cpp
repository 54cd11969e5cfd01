// load_scene: validates a tree file completely (header, section table, checksums, mesh, structure) and only then
// builds the Scene on the mapped or buffered bytes. Any failure throws before an object exists.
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
#include "meshquery/io.hpp"

namespace mq {
namespace {

namespace tf = detail::tree_file;

// Fuzzing builds (fuzz/fuzz_flags.cmake) skip the checksum and hash comparisons, as is customary for libFuzzer
// targets, so mutated inputs reach the structural validation and the queries instead of all failing a checksum.
#ifdef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION
constexpr bool verify_checksums = false;
#else
constexpr bool verify_checksums = true;
#endif
using tf::FileHeader;
using tf::SectionEntry;
using tf::SectionKind;

struct Reader {
  const std::string& name;
  [[noreturn]] void fail(const std::string& what) const { throw Error(name + ": " + what); }
};

std::string n2s(std::uint64_t v) { return std::to_string(v); }

// Checks everything the header alone can tell; `file_size` is the real size of the file.
FileHeader check_header(std::span<const std::byte> bytes, std::uint64_t file_size, const Reader& r) {
  if (bytes.size() < sizeof(tf::magic) || std::memcmp(bytes.data(), tf::magic, sizeof(tf::magic)) != 0)
    r.fail("not a meshquery tree file (no MQTREE magic at offset 0" +
           std::string(bytes.size() < sizeof(tf::magic) ? ": file shorter than the magic)" : ")"));
  if (bytes.size() < sizeof(FileHeader))
    r.fail("truncated: " + n2s(bytes.size()) + " bytes, shorter than the " + n2s(sizeof(FileHeader)) +
           "-byte header");
  FileHeader h;
  std::memcpy(&h, bytes.data(), sizeof(h));
  if (h.endian != tf::endian_tag)
    r.fail(h.endian == 0x04030201u ? "written with the other byte order (endian tag at offset 12)"
                                   : "bad endian tag at offset 12");
  if (h.version != tree_format_version)
    r.fail("format version " + n2s(h.version) + " (at offset 8) is " +
           (h.version < tree_format_version ? "older" : "newer") + " than the version " +
           n2s(tree_format_version) + " this build reads: rebuild the tree with `meshquery build`");
  const std::uint64_t stored = h.header_checksum;
  h.header_checksum = 0;
  if (verify_checksums && tf::checksum(&h, sizeof(h)) != stored) r.fail("header checksum mismatch (header bytes 0..383 damaged)");
  h.header_checksum = stored;
  if (h.header_bytes != sizeof(FileHeader)) r.fail("header size " + n2s(h.header_bytes) + " at offset 16, expected 384");
  if (h.file_bytes != file_size)
    r.fail(file_size < h.file_bytes ? "truncated: " + n2s(file_size) + " bytes, the header says " + n2s(h.file_bytes)
                                    : "trailing bytes: " + n2s(file_size) + " bytes, the header says " +
                                          n2s(h.file_bytes));
  if (h.section_count > tf::max_sections) r.fail("section count " + n2s(h.section_count) + " > 8");
  if (h.structure > static_cast<std::uint8_t>(Structure::kdtree)) r.fail("unknown structure " + n2s(h.structure));
  return h;
}

BuildOptions options_of(const FileHeader& h) {
  BuildOptions o;
  o.structure = static_cast<Structure>(h.structure);
  o.width = h.node_width == 0 ? o.width : h.node_width;
  o.max_leaf_size = static_cast<int>(h.max_leaf_size);
  o.bins = static_cast<int>(h.bins);
  o.traversal_cost = h.traversal_cost;
  o.intersection_cost = h.intersection_cost;
  return o;
}

// The section of `kind` (bounds already checked by check_table, checksum by check_checksums) as a span of T;
// nullopt when absent.
template <class T>
std::optional<std::span<const T>> find_section(std::span<const std::byte> bytes, const FileHeader& h, SectionKind kind,
                                               const Reader& r) {
  std::optional<std::span<const T>> found;
  for (std::uint32_t i = 0; i < h.section_count; ++i) {
    const SectionEntry& e = h.sections[i];
    if (e.kind != static_cast<std::uint32_t>(kind)) continue;
    const std::string what = std::string("section ") + tf::section_name(e.kind) + " (table entry " + n2s(i) + ")";
    if (found) r.fail(what + ": appears twice");
    if (e.element_bytes != sizeof(T))
      r.fail(what + ": element size " + n2s(e.element_bytes) + ", this build expects " + n2s(sizeof(T)));
    const std::byte* data = bytes.data() + e.offset;
    found = std::span<const T>(reinterpret_cast<const T*>(data), e.count);
  }
  return found;
}

template <class T>
std::span<const T> require_section(std::span<const std::byte> bytes, const FileHeader& h, SectionKind kind,
                                   const Reader& r) {
  auto s = find_section<T>(bytes, h, kind, r);
  if (!s) r.fail(std::string("missing section ") + tf::section_name(static_cast<std::uint32_t>(kind)));
  return *s;
}

// The element size this build uses for a section kind (0 for an unknown kind or width).
std::uint32_t expected_element_bytes(std::uint32_t kind, std::uint8_t width) {
  switch (static_cast<SectionKind>(kind)) {
    case SectionKind::positions: return sizeof(Vec3);
    case SectionKind::indices: return sizeof(std::uint32_t);
    case SectionKind::bvh_nodes:
      return width == 4 ? sizeof(detail::WideNode<4>) : width == 8 ? sizeof(detail::WideNode<8>) : 0;
    case SectionKind::bvh_blocks:
      return width == 4 ? sizeof(detail::TriangleBlock<4>) : width == 8 ? sizeof(detail::TriangleBlock<8>) : 0;
    case SectionKind::kd_nodes: return sizeof(detail::KdNode);
    case SectionKind::kd_prims: return sizeof(std::uint32_t);
    case SectionKind::kd_bounds: return sizeof(Aabb);
  }
  return 0;
}

// Every table entry: a known kind with this build's element size, aligned, inside the file (overflow-safe), and
// no two entries overlapping.
void check_table(std::span<const std::byte> bytes, const FileHeader& h, const Reader& r) {
  if (h.structure == static_cast<std::uint8_t>(Structure::bvh) && h.node_width != 4 && h.node_width != 8)
    r.fail("unsupported node width " + n2s(h.node_width) + " (at offset 25)");
  for (std::uint32_t i = 0; i < h.section_count; ++i) {
    const SectionEntry& e = h.sections[i];
    const std::string what = std::string("section ") + tf::section_name(e.kind) + " (table entry " + n2s(i) + ")";
    if (std::strcmp(tf::section_name(e.kind), "unknown") == 0) r.fail(what + ": unknown kind " + n2s(e.kind));
    if (expected_element_bytes(e.kind, h.node_width) == 0)
      r.fail(what + ": not valid with node width " + n2s(h.node_width) + " (at offset 25)");
    if (e.element_bytes != expected_element_bytes(e.kind, h.node_width))
      r.fail(what + ": element size " + n2s(e.element_bytes) + ", this build expects " +
             n2s(expected_element_bytes(e.kind, h.node_width)));
    if (e.offset % tf::alignment != 0 || e.offset < sizeof(FileHeader) || e.offset > bytes.size())
      r.fail(what + ": bad offset " + n2s(e.offset));
    if (e.count > (bytes.size() - e.offset) / e.element_bytes)
      r.fail(what + ": " + n2s(e.count) + " elements of " + n2s(e.element_bytes) + " bytes at offset " +
             n2s(e.offset) + " run past the end of the " + n2s(bytes.size()) + "-byte file");
  }
  for (std::uint32_t i = 0; i < h.section_count; ++i)
    for (std::uint32_t j = i + 1; j < h.section_count; ++j) {
      const SectionEntry& a = h.sections[i];
      const SectionEntry& b = h.sections[j];
      const std::uint64_t a_end = a.offset + a.count * a.element_bytes, b_end = b.offset + b.count * b.element_bytes;
      if (a.offset < b_end && b.offset < a_end) r.fail("sections " + n2s(i) + " and " + n2s(j) + " overlap");
    }
}

// Bytes outside the header and the sections (alignment padding) must be zero, so no byte of the file goes
// unchecked: a flipped bit anywhere is an error.
void check_padding(std::span<const std::byte> bytes, const FileHeader& h, const Reader& r) {
  std::vector<std::pair<std::uint64_t, std::uint64_t>> used{{0, sizeof(FileHeader)}};
  for (std::uint32_t i = 0; i < h.section_count; ++i)
    used.emplace_back(h.sections[i].offset, h.sections[i].offset + h.sections[i].count * h.sections[i].element_bytes);
  std::sort(used.begin(), used.end());
  std::uint64_t pos = 0;
  auto check_gap = [&](std::uint64_t from, std::uint64_t to) {
    for (std::uint64_t b = from; b < to; ++b)
      if (bytes[b] != std::byte{0}) r.fail("non-zero padding byte at offset " + n2s(b));
  };
  for (const auto& [begin, end] : used) {
    if (begin > pos) check_gap(pos, begin);
    pos = std::max(pos, end);
  }
  check_gap(pos, bytes.size());
}

void fail_checksum(const FileHeader& h, std::uint32_t i, const Reader& r) {
  const SectionEntry& e = h.sections[i];
  r.fail(std::string("section ") + tf::section_name(e.kind) + " (table entry " + n2s(i) +
         "): checksum mismatch (bytes " + n2s(e.offset) + ".." + n2s(e.offset + e.count * e.element_bytes) +
         " damaged)");
}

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
Scene parse(const detail::FileBytes& file, const std::string& name, int threads) {
  const Reader r{name};
  const std::span<const std::byte> bytes = file.bytes;
  file.ensure(sizeof(FileHeader));
  const FileHeader h = check_header(bytes, bytes.size(), r);
  check_table(bytes, h, r);
  return detail::with_threads(threads, [&] {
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

Scene load_scene(const std::string& path, LoadMode mode, int threads) {
  const detail::FileBytes file = mode == LoadMode::mmap ? detail::map_file(path) : detail::read_file(path);
  return parse(file, path, threads);
}

Scene load_scene_from_memory(std::span<const std::byte> bytes, const std::string& name, int threads) {
  return parse(detail::copy_to_aligned(bytes), name, threads);
}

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
