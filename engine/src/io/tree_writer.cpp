// serialize_scene / save_scene: header, section table, then 64-byte aligned sections (format: tree_format.hpp).
#include <bit>
#include <cstring>
#include <vector>

#include "bvh/bvh_scene.hpp"
#include "kdtree/kdtree_scene.hpp"
#include "io/tree_format.hpp"
#include "meshquery/io.hpp"

namespace mq {
namespace {

using detail::tree_file::FileHeader;
using detail::tree_file::SectionKind;
static_assert(std::endian::native == std::endian::little, "tree files are written little-endian");

struct PendingSection {
  SectionKind kind;
  std::uint32_t element_bytes;
  std::uint64_t count;
  const void* data;
};

template <class T>
PendingSection section(SectionKind kind, std::span<const T> items) {
  return {kind, static_cast<std::uint32_t>(sizeof(T)), items.size(), items.data()};
}

// The settings that determine the tree. Nothing that varies between identical builds is recorded (the thread
// count is not stored, and build_seconds is written as 0), so the same tree always gives the same bytes.
void fill_build_settings(FileHeader& h, const BuildOptions& o) {
  h.max_leaf_size = static_cast<std::uint32_t>(o.max_leaf_size);
  h.bins = static_cast<std::uint32_t>(o.bins);
  h.traversal_cost = o.traversal_cost;
  h.intersection_cost = o.intersection_cost;
  h.build_quality = o.structure == Structure::bvh ? static_cast<std::uint8_t>(o.quality) : 0;
  h.build_seconds = 0.0;
}

template <int W>
bool add_bvh_sections(const Scene& scene, FileHeader& h, std::vector<PendingSection>& sections) {
  const auto* bvh = dynamic_cast<const detail::BvhScene<W>*>(&scene.impl());
  if (bvh == nullptr) return false;
  const detail::BvhArrays<W>& a = bvh->arrays();
  h.node_width = W;
  h.block_width = W;
  fill_build_settings(h, a.options);
  sections.push_back(section(SectionKind::bvh_nodes, a.nodes));
  sections.push_back(section(SectionKind::bvh_blocks, a.blocks));
  return true;
}

}  // namespace

std::uint64_t triangle_hash(const Mesh& mesh) { return detail::tree_file::hash_triangles(mesh); }

std::vector<std::byte> serialize_scene(const Scene& scene) {
  namespace tf = detail::tree_file;
  const Mesh& mesh = scene.mesh();
  FileHeader h{};
  std::memcpy(h.magic, tf::magic, sizeof(h.magic));
  h.version = tree_format_version;
  h.endian = tf::endian_tag;
  h.header_bytes = sizeof(FileHeader);
  h.structure = static_cast<std::uint8_t>(scene.structure());
  h.triangle_count = mesh.triangle_count();
  h.vertex_count = mesh.vertex_count();
  h.triangle_hash = tf::hash_triangles(mesh);

  std::vector<PendingSection> sections{section(SectionKind::positions, mesh.positions()),
                                       section(SectionKind::indices, mesh.indices())};
  switch (scene.structure()) {
    case Structure::naive:
    case Structure::bbox: fill_build_settings(h, BuildOptions{}); break;
    case Structure::bvh:
      if (!add_bvh_sections<4>(scene, h, sections) && !add_bvh_sections<8>(scene, h, sections))
        throw Error("save_scene: BVH scene of unknown width");
      break;
    case Structure::kdtree: {
      const auto& kd = dynamic_cast<const detail::KdTreeScene&>(scene.impl());
      const detail::KdTreeArrays& a = kd.arrays();
      fill_build_settings(h, a.options);
      sections.push_back(section(SectionKind::kd_nodes, a.nodes));
      sections.push_back(section(SectionKind::kd_prims, a.prim_indices));
      sections.push_back(section(SectionKind::kd_bounds, std::span<const Aabb>(&a.bounds, 1)));
      break;
    }
  }

  std::uint64_t offset = tf::align_up(sizeof(FileHeader));
  h.section_count = static_cast<std::uint32_t>(sections.size());
  for (std::size_t i = 0; i < sections.size(); ++i) {
    const PendingSection& s = sections[i];
    const std::size_t size = s.count * s.element_bytes;
    h.sections[i] = {static_cast<std::uint32_t>(s.kind), s.element_bytes, offset, s.count,
                     tf::checksum(s.data, size)};
    offset = tf::align_up(offset + size);
  }
  h.file_bytes = offset;
  h.header_checksum = tf::checksum(&h, sizeof(h));  // computed with the field still 0

  std::vector<std::byte> out(offset, std::byte{0});
  std::memcpy(out.data(), &h, sizeof(h));
  for (std::size_t i = 0; i < sections.size(); ++i) {
    const std::size_t size = sections[i].count * sections[i].element_bytes;
    if (size > 0) std::memcpy(out.data() + h.sections[i].offset, sections[i].data, size);
  }
  return out;
}

void save_scene(const Scene& scene, const std::string& path) {
  std::vector<std::byte> bytes;
  try {
    bytes = serialize_scene(scene);
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
  write_file_atomically(path, bytes);
}

}  // namespace mq
