#pragma once
// Tuning and test hooks of the integrity-level reader (integrity_reader.cpp).
#include <atomic>
#include <cstddef>

namespace mq::detail {

/// Files of at least this many bytes are checked on two threads at the integrity level when the load may use two, by
/// mmap and into memory alike; smaller ones on one, where handing work to the second thread costs more than it saves.
/// Project VM, wall time, min of 15 blocks of 20 back-to-back loads (the second thread still awake, as in a loop of
/// loads or the bench) and of 8 blocks with 3 ms of sleep before each load (the second thread asleep, as for a single
/// load), one thread -> split, memory buffers reused from the heap: 0.1 MB file, back to back, mmap 0.025 -> 0.028 ms,
/// memory 0.030 -> 0.034 (worse); 0.3 MB: mmap 0.042 -> 0.036, memory 0.054 -> 0.047, after sleep memory 0.095 ->
/// 0.107 (worse); 0.6 MB: mmap 0.060 -> 0.049, memory 0.085 -> 0.064, after sleep mmap even, memory 0.154 -> 0.135;
/// 1.2 MB: 0.094 -> 0.071 and 0.142 -> 0.103, after sleep both better (p25 figures). Into memory, a split load's
/// first thread also copies block pieces once done with its own sections (PieceClaims), so the copying is shared.
inline constexpr std::size_t integrity_split_bytes = std::size_t{512} << 10;

/// For tests: 2 makes every integrity-level load that may use two threads split its work however small the file,
/// 1 never splits; 0 (the default) splits at integrity_split_bytes. The outcome and the message are the same.
inline std::atomic<int> integrity_split_override{0};

}  // namespace mq::detail
