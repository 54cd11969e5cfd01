#pragma once
// The on-disk layout of a tree file (documented for other readers in docs/tree_format.md). Little-endian, no
// pointers: the header and section table, then 64-byte aligned sections addressed by byte offset. Every struct here
// is read in place from a mapped file, so all have fixed sizes and explicit padding (static_asserts below).
#include <cstddef>
#include <cstdint>

namespace mq::detail::tree_file {

/// "MQTREE", then 0x1A (stops `type` on DOS) and '\n' (detects text-mode newline mangling), as PNG does.
inline constexpr unsigned char magic[8] = {'M', 'Q', 'T', 'R', 'E', 'E', 0x1A, '\n'};
/// Written as a native uint32; a big-endian reader (or a byte-swapped file) sees 0x04030201.
inline constexpr std::uint32_t endian_tag = 0x01020304u;
inline constexpr std::size_t alignment = 64;
inline constexpr std::uint32_t max_sections = 8;

/// Section kinds. Each appears at most once; which are required depends on the structure.
enum class SectionKind : std::uint32_t {
  positions = 1,   ///< Vec3 (12 B) x vertex_count: the source mesh vertices
  indices = 2,     ///< uint32 (4 B) x 3 * triangle_count: the source mesh index triples
  bvh_nodes = 3,   ///< WideNode<W> (128 / 256 B): nodes[0] is the root
  bvh_blocks = 4,  ///< TriangleBlock<W> (160 / 320 B): leaf triangles, SoA
  kd_nodes = 5,    ///< KdNode (8 B): depth-first, nodes[0] is the root
  kd_prims = 6,    ///< uint32 (4 B): leaf triangle ids, leaf after leaf
  kd_bounds = 7,   ///< Aabb (24 B) x 1: the KD-tree's root box
};

/// 32 bytes: one entry of the section table.
struct SectionEntry {
  std::uint32_t kind;           ///< SectionKind
  std::uint32_t element_bytes;  ///< size of one element (the struct size the writer was compiled with)
  std::uint64_t offset;         ///< byte offset from the start of the file, a multiple of 64
  std::uint64_t count;          ///< number of elements
  std::uint64_t checksum;       ///< XXH3_64bits of the section's count * element_bytes bytes
};

/// 384 bytes: the file header, at offset 0.
struct FileHeader {
  unsigned char magic[8];          //   0
  std::uint32_t version;           //   8  tree_format_version
  std::uint32_t endian;            //  12  endian_tag
  std::uint32_t header_bytes;      //  16  sizeof(FileHeader)
  std::uint32_t section_count;     //  20  used entries of sections[], <= max_sections
  std::uint8_t structure;          //  24  mq::Structure
  std::uint8_t node_width;         //  25  BVH node width (4, 8); 0 for the other structures
  std::uint8_t block_width;        //  26  leaf triangle-block width, 0 when there are no blocks
  std::uint8_t build_quality;      //  27  mq::BuildQuality (0 standard, 1 fast; 0 for the other structures)
  std::uint32_t reserved1;         //  28  0
  std::uint64_t triangle_count;    //  32
  std::uint64_t vertex_count;      //  40
  std::uint64_t file_bytes;        //  48  total file size: any truncation or extension is detected here
  std::uint64_t triangle_hash;     //  56  mq::triangle_hash of the source mesh
  std::uint32_t max_leaf_size;     //  64  build settings ...
  std::uint32_t bins;              //  68
  float traversal_cost;            //  72
  float intersection_cost;         //  76
  double build_seconds;            //  80
  std::uint64_t reserved2[4];      //  88  0
  std::uint64_t header_checksum;   // 120  XXH3_64bits of the 384 header bytes with this field set to 0
  SectionEntry sections[max_sections];  // 128..384, unused entries all zero
};

static_assert(sizeof(SectionEntry) == 32);
static_assert(sizeof(FileHeader) == 384);
static_assert(offsetof(FileHeader, header_checksum) == 120);
static_assert(offsetof(FileHeader, sections) == 128);
static_assert(sizeof(FileHeader) % alignment == 0);

/// Name of a section kind for messages ("positions", ...), "unknown" otherwise.
const char* section_name(std::uint32_t kind);

/// XXH3_64bits of `size` bytes.
std::uint64_t checksum(const void* data, std::size_t size);

/// checksum(data, size) computed in pieces, front to back: advance_to(end) hashes the bytes up to `end`, so a reader
/// can hash a section just before checking the same bytes, while they are still in cache. digest() feeds whatever
/// is left and returns the same value as checksum(data, size). The bytes must stay valid and unchanged meanwhile.
class IncrementalChecksum {
 public:
  IncrementalChecksum(const void* data, std::size_t size);
  ~IncrementalChecksum();
  IncrementalChecksum(const IncrementalChecksum&) = delete;
  IncrementalChecksum& operator=(const IncrementalChecksum&) = delete;
  /// Hashes bytes [hashed(), min(end, size)); no-op when end <= hashed().
  void advance_to(std::size_t end);
  std::size_t hashed() const { return done_; }
  std::uint64_t digest();

 private:
  const unsigned char* data_;
  std::size_t size_;
  std::size_t done_ = 0;
  void* state_;  // XXH3_state_t, opaque here (xxHash is included by tree_format.cpp only)
};

/// Rounds up to the section alignment.
constexpr std::uint64_t align_up(std::uint64_t n) { return (n + alignment - 1) / alignment * alignment; }

}  // namespace mq::detail::tree_file

namespace mq {
class Mesh;
}
namespace mq::detail::tree_file {
/// mq::triangle_hash: XXH3_64bits over the triangles' corners (9 floats each) in primitive order.
std::uint64_t hash_triangles(const Mesh& mesh);
}  // namespace mq::detail::tree_file
