#include "fsm/scheduler/scheduler.hpp"

#include <algorithm>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <tuple>
#include <unordered_set>

#include "rt/invariant.hpp"

namespace platehand::fsm::scheduler {

const char* to_string(Policy policy) noexcept {
  switch (policy) {
    case Policy::kDispatch: return "dispatch";
    case Policy::kSequential: return "sequential";
  }
  return "?";
}

const char* to_string(DecisionKind kind) noexcept {
  switch (kind) {
    case DecisionKind::kTransfer: return "transfer";
    case DecisionKind::kDone: return "done";
    case DecisionKind::kBlocked: return "blocked";
  }
  return "?";
}

LabState initial_state(const LabModel& lab, const Batch& batch) {
  validate(lab, batch);
  LabState s;
  s.robot_site = lab.start_site;
  s.plates.assign(batch.plates.size(), PlateState{});
  s.occupancy.assign(lab.sites.size(), 0);
  s.known.assign(lab.sites.size(), 0);
  for (const PlateSpec& p : batch.plates) ++s.occupancy[static_cast<std::size_t>(p.route.front())];
  if (!is_completable(lab, batch, s))
    throw std::invalid_argument("the batch cannot finish in this lab: some order of plates always fills a site another needs");
  return s;
}

namespace {
// A plate at `stage` of its route is done when it stands at the route's last site.
bool at_route_end(const Batch& batch, PlateIndex p, int stage) noexcept {
  return stage + 1 >= static_cast<int>(batch.plates[static_cast<std::size_t>(p)].route.size());
}
}  // namespace

bool plate_done(const Batch& batch, const LabState& state, PlateIndex p) noexcept {
  return at_route_end(batch, p, state.plates[static_cast<std::size_t>(p)].stage);
}

bool all_done(const Batch& batch, const LabState& state) noexcept {
  for (PlateIndex p = 0; p < batch.plate_count(); ++p)
    if (!plate_done(batch, state, p)) return false;
  return true;
}

Transfer plan_transfer(const LabModel& lab, const Batch& batch, const LabState& state, PlateIndex p, Policy policy) noexcept {
  PLATEHAND_DEMAND(p >= 0 && p < batch.plate_count() && !plate_done(batch, state, p));
  const PlateSpec& spec = batch.plates[static_cast<std::size_t>(p)];
  const PlateState& plate = state.plates[static_cast<std::size_t>(p)];
  Transfer t;
  t.plate = p;
  t.from = spec.route[static_cast<std::size_t>(plate.stage)];
  t.to = spec.route[static_cast<std::size_t>(plate.stage + 1)];
  const auto f = static_cast<std::size_t>(t.from), to = static_cast<std::size_t>(t.to);
  // Sequential runs as the executor runs a protocol today: the visit starts when the
  // plate's run has ended. Otherwise the robot may drive, dock and look while it runs.
  t.start_s = policy == Policy::kSequential ? std::max(state.now_s, plate.ready_s) : state.now_s;
  // The executor drives to the station and docks and looks at every visit, also at the
  // station it is at (travel_s's diagonal holds that drive).
  t.arrive_s = t.start_s + lab.travel_s[static_cast<std::size_t>(state.robot_site)][f] + lab.times.dock_s + lab.times.marker_look_s;
  t.ready_s = plate.ready_s;
  // The touch is contact with the instrument: never while it runs.
  t.pick_start_s = std::max(t.arrive_s, plate.ready_s) + (lab.touches(state.known[f] != 0) ? lab.times.touch_s : 0.0);
  t.pick_end_s = t.pick_start_s + lab.pick_total_s();
  t.place_start_s = t.pick_end_s + lab.travel_s[f][to] + lab.visit_s(state.known[to] != 0);
  t.end_s = t.place_start_s + lab.place_total_s();
  return t;
}

void apply(const LabModel& lab, const Batch&, const Transfer& t, LabState& state) noexcept {
  PlateState& plate = state.plates[static_cast<std::size_t>(t.plate)];
  ++plate.stage;
  plate.ready_s = t.end_s + lab.sites[static_cast<std::size_t>(t.to)].run_s;
  --state.occupancy[static_cast<std::size_t>(t.from)];
  ++state.occupancy[static_cast<std::size_t>(t.to)];
  state.known[static_cast<std::size_t>(t.from)] = 1;
  state.known[static_cast<std::size_t>(t.to)] = 1;
  state.robot_site = t.to;
  state.now_s = t.end_s;
}

namespace {
struct Search {
  const LabModel& lab;
  const Batch& batch;
  std::vector<int> stage, occupancy;
  std::vector<PlateIndex> order;  // furthest along first
  std::unordered_set<std::uint64_t> seen;
  int nodes = 0, max_nodes = 0;

  bool done(PlateIndex p) const { return at_route_end(batch, p, stage[static_cast<std::size_t>(p)]); }
  std::uint64_t key() const {
    std::uint64_t h = 1469598103934665603ull;  // FNV-1a over the stages
    for (const int s : stage) h = (h ^ static_cast<std::uint64_t>(s + 1)) * 1099511628211ull;
    return h;
  }
  bool run() {
    if (++nodes > max_nodes) return false;
    bool finished = true;
    for (PlateIndex p = 0; p < batch.plate_count() && finished; ++p) finished = done(p);
    if (finished) return true;
    // A state seen before failed (or is being explored further up): a hash collision can
    // only make the answer "no", which the caller treats as unsafe.
    if (!seen.insert(key()).second) return false;
    for (const PlateIndex p : order) {
      if (done(p)) continue;
      const auto& route = batch.plates[static_cast<std::size_t>(p)].route;
      const int s = stage[static_cast<std::size_t>(p)];
      const auto from = static_cast<std::size_t>(route[static_cast<std::size_t>(s)]);
      const auto to = static_cast<std::size_t>(route[static_cast<std::size_t>(s + 1)]);
      if (occupancy[to] >= lab.sites[to].capacity) continue;
      --occupancy[from];
      ++occupancy[to];
      ++stage[static_cast<std::size_t>(p)];
      if (run()) return true;
      --stage[static_cast<std::size_t>(p)];
      --occupancy[to];
      ++occupancy[from];
      if (nodes > max_nodes) return false;
    }
    return false;
  }
};
}  // namespace

bool is_completable(const LabModel& lab, const Batch& batch, const LabState& state, int max_nodes) {
  Search s{lab, batch, {}, state.occupancy, {}, {}, 0, max_nodes};
  for (const PlateState& p : state.plates) s.stage.push_back(p.stage);
  s.order.resize(batch.plates.size());
  std::iota(s.order.begin(), s.order.end(), 0);
  auto remaining = [&](PlateIndex p) {
    return static_cast<int>(batch.plates[static_cast<std::size_t>(p)].route.size()) - 1 - s.stage[static_cast<std::size_t>(p)];
  };
  std::stable_sort(s.order.begin(), s.order.end(), [&](PlateIndex a, PlateIndex b) { return remaining(a) < remaining(b); });
  return s.run();
}

namespace {
// The safe transfers in rank order, at most `limit` of them.
std::vector<Transfer> safe_transfers(const LabModel& lab, const Batch& batch, const LabState& state, Policy policy,
                                     std::size_t limit, int& possible) {
  // Sequential: the plate in flight, else the first one not started.
  PlateIndex only = -1;
  if (policy == Policy::kSequential) {
    for (PlateIndex p = 0; p < batch.plate_count() && only < 0; ++p)
      if (!plate_done(batch, state, p) && state.plates[static_cast<std::size_t>(p)].stage > 0) only = p;
    for (PlateIndex p = 0; p < batch.plate_count() && only < 0; ++p)
      if (!plate_done(batch, state, p)) only = p;
  }
  std::vector<Transfer> candidates;
  for (PlateIndex p = 0; p < batch.plate_count(); ++p) {
    if (plate_done(batch, state, p) || (only >= 0 && p != only)) continue;
    const auto& route = batch.plates[static_cast<std::size_t>(p)].route;
    const auto to = static_cast<std::size_t>(route[static_cast<std::size_t>(state.plates[static_cast<std::size_t>(p)].stage + 1)]);
    if (state.occupancy[to] >= lab.sites[to].capacity) continue;  // its next site is full
    candidates.push_back(plan_transfer(lab, batch, state, p, policy));
  }
  auto rank = [&](const Transfer& t) {
    return std::make_tuple(t.pick_start_s, t.end_s, -state.plates[static_cast<std::size_t>(t.plate)].stage, t.plate);
  };
  std::sort(candidates.begin(), candidates.end(), [&](const Transfer& a, const Transfer& b) { return rank(a) < rank(b); });
  possible = static_cast<int>(candidates.size());
  std::vector<Transfer> safe;
  LabState after;
  for (const Transfer& t : candidates) {
    after = state;
    apply(lab, batch, t, after);
    if (is_completable(lab, batch, after)) safe.push_back(t);
    if (safe.size() >= limit) break;
  }
  return safe;
}

// The makespan of finishing from `state` by the rank rule alone.
double greedy_makespan(const LabModel& lab, const Batch& batch, LabState state) {
  int possible = 0;
  for (;;) {
    const std::vector<Transfer> next = safe_transfers(lab, batch, state, Policy::kDispatch, 1, possible);
    if (next.empty()) return all_done(batch, state) ? state.now_s : std::numeric_limits<double>::infinity();
    apply(lab, batch, next.front(), state);
  }
}
}  // namespace

Decision next_transfer(const LabModel& lab, const Batch& batch, const LabState& state, Policy policy) {
  Decision d;
  if (all_done(batch, state)) {
    d.kind = DecisionKind::kDone;
    return d;
  }
  // Small batches look ahead: each of the best few safe transfers is followed by the rank
  // rule to the end, and the one that finishes first is taken (a pilot method; ties keep
  // the rank order). Large ones take the rank rule's choice, which stays under a
  // millisecond at 50 plates.
  const bool pilot = policy == Policy::kDispatch && batch.plate_count() <= kPilotMaxPlates;
  const std::vector<Transfer> safe = safe_transfers(lab, batch, state, policy, pilot ? kPilotCandidates : 1, d.candidates);
  if (safe.empty()) {
    d.kind = DecisionKind::kBlocked;
    return d;
  }
  d.kind = DecisionKind::kTransfer;
  d.transfer = safe.front();
  if (safe.size() > 1) {
    double best = std::numeric_limits<double>::infinity();
    for (const Transfer& t : safe) {
      LabState after = state;
      apply(lab, batch, t, after);
      const double makespan = greedy_makespan(lab, batch, after);
      if (makespan < best - 1e-9) {
        best = makespan;
        d.transfer = t;
      }
    }
  }
  return d;
}

}  // namespace platehand::fsm::scheduler
