#include "io/file_bytes.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <algorithm>
#include <new>
#include <string>

#include "build/executor.hpp"
#include "meshquery/types.hpp"

namespace mq::detail {
namespace {

struct Mapping {
  void* data = nullptr;
  std::size_t size = 0;
  ~Mapping() {
    if (data != nullptr) ::munmap(data, size);
  }
};

// Closes a descriptor on every path out of a function.
struct Descriptor {
  int fd = -1;
  ~Descriptor() {
    if (fd >= 0) ::close(fd);
  }
};

std::string errno_text() { return std::strerror(errno); }

// Opens `path` and returns its size; throws mq::Error naming the file.
std::size_t open_regular(const std::string& path, Descriptor& d) {
  d.fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (d.fd < 0) throw Error(path + ": cannot open: " + errno_text());
  struct stat st {};
  if (::fstat(d.fd, &st) != 0) throw Error(path + ": cannot stat: " + errno_text());
  if (!S_ISREG(st.st_mode)) throw Error(path + ": not a regular file");
  return static_cast<std::size_t>(st.st_size);
}

// fetch and fetch_all over `fill(from, to)`, which makes bytes [from, to) of the buffer valid.
template <class Fill>
FileBytes filled_on_demand(std::shared_ptr<AlignedBuffer> buffer, std::span<const std::byte> bytes, Fill fill) {
  const std::size_t size = bytes.size();
  auto done = std::make_shared<std::size_t>(0);  // bytes [0, done) are valid
  auto fetch = [fill, done, size](std::size_t end) {
    end = std::min(end, size);
    if (*done >= end) return;
    fill(*done, end);
    *done = end;
  };
  // The rest in pieces of one huge page on the arena's threads, each thread first-touching (zeroing) the pages it
  // fills.
  auto fetch_all = [fill, done, size] {
    if (*done >= size) return;
    constexpr std::size_t piece = AlignedBuffer::huge_page;
    const std::size_t from = *done, pieces = (size - from + piece - 1) / piece;
    parallel_for(pieces, 1, [&](std::size_t begin, std::size_t end) {
      fill(from + begin * piece, std::min(size, from + end * piece));
    });
    *done = size;
  };
  auto fetch_range = [fill, size](std::size_t from, std::size_t to) { fill(std::min(from, size), std::min(to, size)); };
  auto fetched_all = [done, size] { *done = size; };
  return {std::move(buffer), bytes, std::move(fetch), std::move(fetch_all), std::move(fetch_range),
          std::move(fetched_all)};
}

}  // namespace

AlignedBuffer::AlignedBuffer(std::size_t size) {
  const bool huge = size >= huge_threshold;
  // Huge: whole 2 MiB pages from a 2 MiB boundary (the last one partly unused), so one more huge page of slack for
  // aligning inside the block. malloc, not aligned_alloc: glibc serves every aligned request of a size it has seen
  // freed with a fresh mapping again (its dynamic mmap threshold), while a plain request of the same size gets the
  // freed memory back.
  const std::size_t alignment = huge ? huge_page : 64;
  const std::size_t used = size == 0 ? 64 : huge ? (size + huge_page - 1) & ~(huge_page - 1) : size;
  if (used < size || used > SIZE_MAX - alignment) throw std::bad_alloc();  // wrapped around
  region = std::malloc(used + alignment);
  if (region == nullptr) throw std::bad_alloc();
  const auto start = (reinterpret_cast<std::uintptr_t>(region) + alignment - 1) & ~(std::uintptr_t{alignment} - 1);
  data = reinterpret_cast<std::byte*>(start);
#ifdef MADV_HUGEPAGE
  if (huge) ::madvise(data, used, MADV_HUGEPAGE);  // a hint: failure is harmless
#endif
  if (poison_new_buffers.load(std::memory_order_relaxed)) std::memset(data, 0xA5, used);
}

AlignedBuffer::~AlignedBuffer() { std::free(region); }

FileBytes map_file(const std::string& path) {
  Descriptor d;
  const std::size_t size = open_regular(path, d);
  if (size == 0) return {std::make_shared<int>(0), {}, {}, {}, {}, {}};
  auto mapping = std::make_shared<Mapping>();
  // No MAP_POPULATE: validation touches every page anyway, and the kernel's fault-around maps a cached file 16 pages
  // per fault, which costs less than populating page by page (project VM, CPU time of integrity loads, t1: 1.4 MB
  // file 0.17 -> 0.14 ms, 58 MB file 8.2 -> 7.5 ms; full proof unchanged or slightly faster).
  constexpr int flags = MAP_PRIVATE;
  void* p = ::mmap(nullptr, size, PROT_READ, flags, d.fd, 0);
  if (p == MAP_FAILED) throw Error(path + ": cannot map: " + errno_text());
#ifdef MADV_HUGEPAGE
  // Where the file is not cached yet, page faults then read it into large folios (2 MiB where the file is that
  // long), which this and later loads (of any process) map a folio at a time: one page-table entry per 2 MiB
  // instead of 512. Project VM, kernel 6.18, ext4, file evicted then read in by a mapping: 57 MB tree, 54 of 55 MiB
  // PMD-mapped with the hint, 14 MiB without, mapping it again then costs 0.22 instead of 2.3 ms; 1.4 MB tree,
  // mapping again 0.026 instead of 0.114 ms. Folios already cached are used as they are. A hint: failure is harmless.
  ::madvise(p, size, MADV_HUGEPAGE);
#endif
  mapping->data = p;
  mapping->size = size;
  const std::span<const std::byte> bytes(static_cast<const std::byte*>(p), size);
  return {std::move(mapping), bytes, {}, {}, {}, {}};
}

FileBytes read_file(const std::string& path) {
  auto d = std::make_shared<Descriptor>();
  const std::size_t size = open_regular(path, *d);
  auto buffer = std::make_shared<AlignedBuffer>(size);
  const std::span<const std::byte> bytes(buffer->data, size);
  // Reads [from, to) completely (pread: no shared file offset, so ranges can be read side by side).
  auto read_range = [d, buffer, path](std::size_t from, std::size_t to) {
    while (from < to) {
      const ssize_t n = ::pread(d->fd, buffer->data + from, to - from, static_cast<off_t>(from));
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) throw Error(path + ": read failed: " + errno_text());
      if (n == 0) throw Error(path + ": truncated while reading (the file ended at byte " + std::to_string(from) + ")");
      from += static_cast<std::size_t>(n);
    }
  };
  return filled_on_demand(std::move(buffer), bytes, std::move(read_range));
}

FileBytes copy_to_aligned(std::span<const std::byte> bytes) {
  auto buffer = std::make_shared<AlignedBuffer>(bytes.size());
  const std::span<const std::byte> view(buffer->data, bytes.size());
  auto copy_range = [buffer, bytes](std::size_t from, std::size_t to) {
    if (to > from) std::memcpy(buffer->data + from, bytes.data() + from, to - from);
  };
  return filled_on_demand(std::move(buffer), view, std::move(copy_range));
}

}  // namespace mq::detail
