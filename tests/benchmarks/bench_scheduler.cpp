// The scheduler's decision mid-batch: a large lab (50 plates, 10 processors) and a small one
// with the pilot look-ahead (8 plates, 3 processors).
#include <random>
#include <string>

#include <benchmark/benchmark.h>

#include "fsm/scheduler/schedule.hpp"
#include "fsm/scheduler/scheduler.hpp"

namespace {
using namespace platehand::fsm::scheduler;

struct Case {
  LabModel lab;
  Batch batch;
  LabState state;
};

Case make_case(int plates, int processors) {
  Case c;
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> run(30.0, 600.0), drive(5.0, 40.0);
  c.lab.sites.push_back({"storage", SiteKind::kStorage, plates, 0.0});
  for (int i = 0; i < processors; ++i) c.lab.sites.push_back({std::string("p").append(std::to_string(i)), SiteKind::kProcessor, 1, run(rng)});
  c.lab.sites.push_back({"discard", SiteKind::kDiscard, plates, 0.0});
  const std::size_t n = c.lab.sites.size();
  c.lab.travel_s.assign(n, std::vector<double>(n, 0.0));
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = a + 1; b < n; ++b) c.lab.travel_s[a][b] = c.lab.travel_s[b][a] = drive(rng);
  for (int p = 0; p < plates; ++p) {
    std::vector<SiteIndex> route = {0};
    for (int k = 0; k < 4; ++k) route.push_back(1 + static_cast<SiteIndex>((p + k) % processors));
    route.push_back(static_cast<SiteIndex>(n - 1));
    c.batch.plates.push_back({std::string("P").append(std::to_string(p)), route});
  }
  c.state = initial_state(c.lab, c.batch);
  // Mid-batch: the first third of the schedule done.
  const ScheduleResult r = run_schedule(c.lab, c.batch, Policy::kDispatch);
  for (std::size_t k = 0; k < r.transfers.size() / 3; ++k) apply(c.lab, c.batch, r.transfers[k], c.state);
  return c;
}

// Args: plates, processors. 8 plates take the pilot look-ahead (up to 16 plates); 50 do not.
void BM_SchedulerDecision(benchmark::State& state) {
  const Case c = make_case(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  for (auto _ : state) {
    const Decision d = next_transfer(c.lab, c.batch, c.state);
    benchmark::DoNotOptimize(d);
  }
}
BENCHMARK(BM_SchedulerDecision)->Args({50, 10})->Args({8, 3})->ArgNames({"plates", "processors"})->Unit(benchmark::kMicrosecond);
}  // namespace
