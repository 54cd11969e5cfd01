#pragma once
// The bytes of a tree file plus whatever keeps them alive: a read-only mapping or an owned aligned buffer.
#include <cstddef>
#include <memory>
#include <span>
#include <string>

namespace mq::detail {

struct FileBytes {
  std::shared_ptr<const void> owner;  ///< the mapping or buffer; shared with the Scene built on it
  std::span<const std::byte> bytes;   ///< 64-byte aligned start (page aligned for a mapping)
};

/// Maps `path` read-only (POSIX mmap). Throws mq::Error naming the file when it is missing or unreadable.
/// An empty file gives an empty span (nothing to map).
FileBytes map_file(const std::string& path);

/// Reads `path` into a 64-byte aligned buffer. Throws mq::Error naming the file.
FileBytes read_file(const std::string& path);

/// Copies `bytes` into a 64-byte aligned buffer.
FileBytes copy_to_aligned(std::span<const std::byte> bytes);

}  // namespace mq::detail
