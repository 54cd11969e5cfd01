// The tree reader's shared pieces: header, section table, padding and checksum errors (tree_sections.hpp).
#include "io/tree_sections.hpp"

#include <algorithm>
#include <cstring>

#include "bvh/triangle_block.hpp"
#include "bvh/wide_node.hpp"
#include "kdtree/kd_node.hpp"
#include "meshquery/types.hpp"

namespace mq::detail::tree_read {
namespace {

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

}  // namespace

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
  if (h.build_quality > static_cast<std::uint8_t>(BuildQuality::fast) ||
      (h.build_quality != 0 && h.structure != static_cast<std::uint8_t>(Structure::bvh)))
    r.fail("unknown build quality " + n2s(h.build_quality) + " (at offset 27)");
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
  o.quality = static_cast<BuildQuality>(h.build_quality);
  return o;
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

// The byte ranges [from, to) outside the header and the sections (alignment padding), in file order.
std::vector<std::pair<std::uint64_t, std::uint64_t>> padding_gaps(std::uint64_t file_size, const FileHeader& h) {
  std::vector<std::pair<std::uint64_t, std::uint64_t>> used{{0, sizeof(FileHeader)}}, gaps;
  for (std::uint32_t i = 0; i < h.section_count; ++i)
    used.emplace_back(h.sections[i].offset, h.sections[i].offset + h.sections[i].count * h.sections[i].element_bytes);
  std::sort(used.begin(), used.end());
  std::uint64_t pos = 0;
  for (const auto& [begin, end] : used) {
    if (begin > pos) gaps.emplace_back(pos, begin);
    pos = std::max(pos, end);
  }
  if (file_size > pos) gaps.emplace_back(pos, file_size);
  return gaps;
}

// Bytes outside the header and the sections (alignment padding) must be zero, so no byte of the file goes
// unchecked: a flipped bit anywhere is an error.
void check_padding(std::span<const std::byte> bytes, const FileHeader& h, const Reader& r) {
  for (const auto& [from, to] : padding_gaps(bytes.size(), h))
    for (std::uint64_t b = from; b < to; ++b)
      if (bytes[b] != std::byte{0}) r.fail("non-zero padding byte at offset " + n2s(b));
}

[[noreturn]] void fail_checksum(const FileHeader& h, std::uint32_t i, const Reader& r) {
  const SectionEntry& e = h.sections[i];
  r.fail(std::string("section ") + tf::section_name(e.kind) + " (table entry " + n2s(i) +
         "): checksum mismatch (bytes " + n2s(e.offset) + ".." + n2s(e.offset + e.count * e.element_bytes) +
         " damaged)");
}

}  // namespace mq::detail::tree_read
