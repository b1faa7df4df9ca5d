#include "rt/cycle_stats.hpp"

#include <algorithm>
#include <cmath>

namespace platehand::rt {

namespace {
constexpr std::int64_t kFineBinNs = 1'000;
constexpr std::int64_t kCoarseBinNs = 100'000;
constexpr std::int64_t kFineLimitNs = kFineBinNs * LatencyHistogram::kFineBins;

int bin_of(std::int64_t v) noexcept {
  if (v < 0) v = 0;
  if (v < kFineLimitNs) return static_cast<int>(v / kFineBinNs);
  const std::int64_t coarse = (v - kFineLimitNs) / kCoarseBinNs;
  return static_cast<int>(std::min<std::int64_t>(LatencyHistogram::kFineBins + coarse, LatencyHistogram::kBins - 1));
}
std::int64_t upper_edge(int bin) noexcept {
  if (bin < LatencyHistogram::kFineBins) return (bin + 1) * kFineBinNs;
  return kFineLimitNs + (bin - LatencyHistogram::kFineBins + 1) * kCoarseBinNs;
}
}  // namespace

void LatencyHistogram::record(std::int64_t value_ns) noexcept {
  if (value_ns < 0) value_ns = 0;
  ++bins_[static_cast<std::size_t>(bin_of(value_ns))];
  ++count_;
  sum_ns_ += value_ns;
  max_ns_ = std::max(max_ns_, value_ns);
}

std::int64_t LatencyHistogram::quantile_ns(double q) const noexcept {
  if (count_ == 0) return 0;
  q = std::clamp(q, 0.0, 1.0);
  const auto rank = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count_)));
  std::uint64_t seen = 0;
  for (int b = 0; b < kBins; ++b) {
    seen += bins_[static_cast<std::size_t>(b)];
    if (seen >= std::max<std::uint64_t>(rank, 1)) return b == kBins - 1 ? max_ns_ : std::min(upper_edge(b), max_ns_);
  }
  return max_ns_;
}

std::int64_t LatencyHistogram::bin_upper_edge_ns(int b) noexcept { return upper_edge(b); }

std::uint64_t LatencyHistogram::count_at_or_below(std::int64_t edge_ns) const noexcept {
  std::uint64_t n = 0;
  for (int b = 0; b < kBins - 1; ++b) {
    if (upper_edge(b) > edge_ns) break;
    n += bins_[static_cast<std::size_t>(b)];
  }
  return n;
}

CycleStatsSummary CycleStats::summary() const noexcept {
  CycleStatsSummary s;
  s.cycles = cycles_;
  s.overruns = overruns_;
  s.missed_cycles = missed_cycles_;
  auto us = [](std::int64_t ns) { return static_cast<double>(ns) / 1000.0; };
  s.wakeup_p50_us = us(wakeup_.quantile_ns(0.5));
  s.wakeup_p99_us = us(wakeup_.quantile_ns(0.99));
  s.wakeup_p999_us = us(wakeup_.quantile_ns(0.999));
  s.wakeup_max_us = us(wakeup_.max_ns());
  s.exec_p50_us = us(execution_.quantile_ns(0.5));
  s.exec_p99_us = us(execution_.quantile_ns(0.99));
  s.exec_p999_us = us(execution_.quantile_ns(0.999));
  s.exec_max_us = us(execution_.max_ns());
  s.longest_gap_us = us(longest_gap_ns_);
  return s;
}

}  // namespace platehand::rt
