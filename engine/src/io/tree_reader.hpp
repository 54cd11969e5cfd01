#pragma once
// Tuning and test hooks of the integrity-level reader (integrity_reader.cpp).
#include <atomic>
#include <cstddef>

namespace mq::detail {

/// Files of at least this many bytes are checked on two threads at the integrity level when the load may use two
/// (smaller ones on one: handing work to a second thread costs more than it saves; on the project's VM a forced
/// split of a 3.5 MB file saved nothing in wall time, while a 57 MB file's calling thread went from 7.6 to 4.0 ms;
/// loading into memory, forced splits of the 1.4 and 3.5 MB files saved nothing either: wall min of 300-500 loads
/// 0.27 / 0.27 ms and 0.65-0.70 / 0.63-0.66 ms unsplit / split).
inline constexpr std::size_t integrity_split_bytes = std::size_t{4} << 20;

/// For tests: 2 makes every integrity-level load that may use two threads split its work however small the file,
/// 1 never splits; 0 (the default) splits at integrity_split_bytes. The outcome and the message are the same.
inline std::atomic<int> integrity_split_override{0};

}  // namespace mq::detail
