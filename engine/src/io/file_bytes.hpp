#pragma once
// The bytes of a tree file plus whatever keeps them alive: a read-only mapping or an owned aligned buffer.
#include <atomic>
#include <cstddef>
#include <functional>
#include <memory>
#include <span>
#include <string>

namespace mq::detail {

/// An owned, uninitialised buffer from the C allocator (malloc), which hands out memory freed earlier in the process
/// again, as the builder's arrays get theirs: a load repeated after freeing the previous Scene reuses its memory
/// (no page faults), a load into fresh memory pays the kernel's first-touch faults and zeroing. Buffers of
/// huge_threshold bytes or more are whole 2 MiB pages, 2 MiB aligned, and ask for transparent huge pages:
/// first-touching a fresh 4 KiB page is the dominant cost of reading a file into fresh memory (one fault per page;
/// under virtualisation each costs microseconds: a 1.4 MB file took 5.5 ms on the project's VM), and 2 MiB pages
/// cut the faults 512x. Where huge pages are unavailable madvise fails harmlessly. The contents are unspecified until
/// written (readers fetch before they read: FileBytes::fetch). Throws std::bad_alloc.
struct AlignedBuffer {
  static constexpr std::size_t huge_page = std::size_t{2} << 20;
  static constexpr std::size_t huge_threshold = std::size_t{256} << 10;
  void* region = nullptr;     ///< what malloc returned
  std::byte* data = nullptr;  ///< 64-byte aligned (2 MiB aligned from huge_threshold on), at least `size` bytes
  explicit AlignedBuffer(std::size_t size);
  ~AlignedBuffer();
  AlignedBuffer(const AlignedBuffer&) = delete;
  AlignedBuffer& operator=(const AlignedBuffer&) = delete;
};

/// For tests: when set, every new AlignedBuffer is filled with 0xA5 bytes before use, so a reader that reads a byte
/// before fetching it sees garbage rather than zeros or an earlier load's bytes (no load's outcome may change).
inline std::atomic<bool> poison_new_buffers{false};

struct FileBytes {
  std::shared_ptr<const void> owner;  ///< the mapping or buffer; shared with the Scene built on it
  std::span<const std::byte> bytes;   ///< 64-byte aligned start (page aligned for a mapping); the whole file
  /// Set when the buffer is filled on demand (read_file, copy_to_aligned): fetch(end) makes bytes [0, end) hold
  /// the file's bytes (unspecified before; throws mq::Error if the file shrank meanwhile). Filling piece by piece
  /// lets the reader check each piece while it is still in cache. Unset for a mapping: all bytes are there.
  std::function<void(std::size_t)> fetch;
  /// Set with fetch: like fetch(bytes.size()), in pieces on the current arena's threads (build/executor.hpp).
  std::function<void()> fetch_all;
  /// Set with fetch: makes bytes [from, to) valid without recording it, so threads can fill disjoint ranges side by
  /// side; the caller must cover every byte it reads and then call fetched_all().
  std::function<void(std::size_t, std::size_t)> fetch_range;
  /// Set with fetch: records that every byte is valid (after fetch_range covered them all).
  std::function<void()> fetched_all;
  /// Makes bytes [from, to) valid (see fetch_range); a no-op for a mapping.
  void ensure_range(std::size_t from, std::size_t to) const {
    if (fetch_range && to > from) fetch_range(from, to);
  }
  /// Makes bytes [0, end) valid (see fetch).
  void ensure(std::size_t end) const {
    if (fetch) fetch(end);
  }
  /// Makes every byte valid, reading on all the current arena's threads.
  void ensure_all() const {
    if (fetch_all) fetch_all();
  }
};

/// Maps `path` read-only (POSIX mmap). Throws mq::Error naming the file when it is missing or unreadable.
/// An empty file gives an empty span (nothing to map).
FileBytes map_file(const std::string& path);

/// A 64-byte aligned buffer for the file's current size, filled on demand by fetch (which reads the file).
/// Throws mq::Error naming the file.
FileBytes read_file(const std::string& path);

/// A 64-byte aligned buffer for `bytes`, filled on demand by fetch (which copies); `bytes` must outlive fetch.
FileBytes copy_to_aligned(std::span<const std::byte> bytes);

}  // namespace mq::detail
