#pragma once
// Tuning and test hooks of the integrity-level reader (integrity_reader.cpp).
#include <atomic>
#include <cstddef>

namespace mq::detail {

/// Files of at least this many bytes are checked on two threads at the integrity level when the load may use two
/// (smaller ones on one: handing work to a second thread costs more than it saves; on the project's VM a forced
/// split of a 3.5 MB file saved nothing in wall time, while a 57 MB file's calling thread went from 7.6 to 4.0 ms).
inline constexpr std::size_t integrity_split_bytes = std::size_t{4} << 20;
/// The same when loading into memory (LoadMode::memory, load_scene_from_memory): there the copy and the zeroing of
/// fresh pages make each byte cost about 1.5x as much as mapped, and the copying is shared between the threads, so
/// the split pays from a file of more than one 2 MiB page (project VM, wall time in one process with the load's
/// threads at real-time priority, so other sessions' builds could not delay the second thread: 3.5 MB file 0.45-0.51
/// -> 0.39-0.41 ms split; the 1.4 MB file neither gained nor lost, 0.20-0.24 ms either way). Measured without that
/// priority, with the other core busy, the second thread rarely started in time and the split showed no gain.
inline constexpr std::size_t integrity_split_bytes_memory = std::size_t{2} << 20;

/// For tests: 2 makes every integrity-level load that may use two threads split its work however small the file,
/// 1 never splits; 0 (the default) splits at integrity_split_bytes (integrity_split_bytes_memory into memory). The
/// outcome and the message are the same.
inline std::atomic<int> integrity_split_override{0};

}  // namespace mq::detail
