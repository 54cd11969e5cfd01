#pragma once
// Peak memory of a case: the process's resident high-water mark (VmHWM), reset before the case through
// /proc/self/clear_refs ("5" resets the peak, Linux >= 4.0). Linux only; 0 when unavailable.
#include <cstdint>
#include <fstream>
#include <string>

namespace mqb {

/// Current resident set size (VmRSS) or peak (VmHWM) in bytes; 0 when /proc is unavailable.
inline std::uint64_t proc_status_bytes(const char* field) {
  std::ifstream in("/proc/self/status");
  std::string key;
  std::uint64_t kib = 0;
  while (in >> key) {
    if (key == field) {
      in >> kib;
      return kib * 1024;
    }
    std::getline(in, key);
  }
  return 0;
}

/// Resets the peak to the current RSS; returns false when the kernel does not allow it.
inline bool reset_peak_rss() {
  std::ofstream out("/proc/self/clear_refs");
  out << "5";
  return static_cast<bool>(out);
}

/// Measures how far the peak RSS rises above the RSS at construction.
class PeakMemory {
 public:
  PeakMemory() : ok_(reset_peak_rss()), base_(proc_status_bytes("VmRSS:")) {}
  /// Bytes of peak RSS above the starting RSS (0 when unsupported).
  std::uint64_t rise() const {
    const std::uint64_t peak = proc_status_bytes("VmHWM:");
    return ok_ && peak > base_ ? peak - base_ : 0;
  }

 private:
  bool ok_;
  std::uint64_t base_;
};

}  // namespace mqb
