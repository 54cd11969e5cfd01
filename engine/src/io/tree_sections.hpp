#pragma once
// The tree reader's shared pieces (tree_reader.cpp: the API and Validation::full; integrity_reader.cpp:
// Validation::integrity): the header, the section table, typed section views, padding, checksum errors.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "io/file_bytes.hpp"
#include "io/tree_format.hpp"
#include "meshquery/io.hpp"

namespace mq::detail::tree_read {

namespace tf = tree_file;

// Fuzzing builds (fuzz/fuzz_flags.cmake) skip the checksum and hash comparisons, as is customary for libFuzzer
// targets, so mutated inputs reach the structural validation and the queries instead of all failing a checksum.
#ifdef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION
inline constexpr bool verify_checksums = false;
#else
inline constexpr bool verify_checksums = true;
#endif
using tf::FileHeader;
using tf::SectionEntry;
using tf::SectionKind;

/// Errors name the file: "<name>: <what>".
struct Reader {
  const std::string& name;
  [[noreturn]] void fail(const std::string& what) const { throw Error(name + ": " + what); }
};

inline std::string n2s(std::uint64_t v) { return std::to_string(v); }

/// Checks everything the header alone can tell (magic, endianness, version, header checksum, sizes, counts);
/// `file_size` is the real size of the file. Throws through `r`.
FileHeader check_header(std::span<const std::byte> bytes, std::uint64_t file_size, const Reader& r);

/// The build settings the header records.
BuildOptions options_of(const FileHeader& h);

/// Every table entry: a known kind with this build's element size, aligned, inside the file (overflow-safe), and
/// no two entries overlapping.
void check_table(std::span<const std::byte> bytes, const FileHeader& h, const Reader& r);

/// The byte ranges [from, to) outside the header and the sections (alignment padding), in file order.
std::vector<std::pair<std::uint64_t, std::uint64_t>> padding_gaps(std::uint64_t file_size, const FileHeader& h);

/// Bytes outside the header and the sections (alignment padding) must be zero, so no byte of the file goes
/// unchecked: a flipped bit anywhere is an error.
void check_padding(std::span<const std::byte> bytes, const FileHeader& h, const Reader& r);

/// Throws the checksum mismatch of table entry i.
[[noreturn]] void fail_checksum(const FileHeader& h, std::uint32_t i, const Reader& r);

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

/// Validation::integrity (integrity_reader.cpp): the checksums and the structural checks fused into one pass over
/// the bytes, then the Scene. Called after check_header and check_table, inside the load's thread arena.
Scene parse_integrity(const FileBytes& file, const FileHeader& h, const Reader& r, int threads);

}  // namespace mq::detail::tree_read
