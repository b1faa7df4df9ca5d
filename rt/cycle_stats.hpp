#pragma once
// Fixed-bin latency histograms: no allocation, O(1) record, quantiles on demand.
#include <array>
#include <cstdint>

namespace platehand::rt {

// 1 us bins up to 2 ms, then 100 us bins up to 100 ms; beyond goes to the last bin
// (the exact maximum is tracked separately).
class LatencyHistogram {
 public:
  static constexpr int kFineBins = 2000;
  static constexpr int kCoarseBins = 980;
  static constexpr int kBins = kFineBins + kCoarseBins;

  void record(std::int64_t value_ns) noexcept;  // RT
  void reset() noexcept { *this = LatencyHistogram(); }
  std::uint64_t count() const noexcept { return count_; }
  std::int64_t max_ns() const noexcept { return max_ns_; }
  // Upper edge of the bin holding quantile q in [0, 1], clamped to max; 0 when empty.
  std::int64_t quantile_ns(double q) const noexcept;
  double mean_ns() const noexcept { return count_ ? static_cast<double>(sum_ns_) / count_ : 0.0; }
  std::int64_t sum_ns() const noexcept { return sum_ns_; }
  // Non-RT: samples in bins whose upper edge is <= `edge_ns` (a Prometheus bucket's count,
  // exact when `edge_ns` is a bin edge: 1 us steps to 2 ms, 100 us steps beyond).
  std::uint64_t count_at_or_below(std::int64_t edge_ns) const noexcept;
  // Non-RT: the count of bin `b` and its upper edge.
  std::uint32_t bin_count(int b) const noexcept { return bins_[static_cast<std::size_t>(b)]; }
  static std::int64_t bin_upper_edge_ns(int b) noexcept;

 private:
  std::array<std::uint32_t, kBins> bins_{};
  std::uint64_t count_ = 0;
  std::int64_t max_ns_ = 0;
  std::int64_t sum_ns_ = 0;
};

struct CycleStatsSummary {
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;        // cycles whose work ended past the next deadline
  std::uint64_t missed_cycles = 0;   // whole periods skipped because of overruns
  double wakeup_p50_us = 0, wakeup_p99_us = 0, wakeup_p999_us = 0, wakeup_max_us = 0;
  double exec_p50_us = 0, exec_p99_us = 0, exec_p999_us = 0, exec_max_us = 0;
  double longest_gap_us = 0;         // longest time between two consecutive wake-ups
};

class CycleStats {
 public:
  void record_cycle(std::int64_t wakeup_latency_ns, std::int64_t execution_ns) noexcept {  // RT
    wakeup_.record(wakeup_latency_ns);
    execution_.record(execution_ns);
    ++cycles_;
  }
  void record_gap(std::int64_t gap_ns) noexcept {  // RT
    if (gap_ns > longest_gap_ns_) longest_gap_ns_ = gap_ns;
  }
  void record_overrun(std::uint64_t missed_cycles) noexcept {  // RT
    ++overruns_;
    missed_cycles_ += missed_cycles;
  }
  void reset() noexcept { *this = CycleStats(); }
  CycleStatsSummary summary() const noexcept;
  const LatencyHistogram& wakeup() const noexcept { return wakeup_; }
  const LatencyHistogram& execution() const noexcept { return execution_; }

 private:
  LatencyHistogram wakeup_;
  LatencyHistogram execution_;
  std::uint64_t cycles_ = 0;
  std::uint64_t overruns_ = 0;
  std::uint64_t missed_cycles_ = 0;
  std::int64_t longest_gap_ns_ = 0;
};

}  // namespace platehand::rt
