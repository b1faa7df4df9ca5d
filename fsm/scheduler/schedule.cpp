#include "fsm/scheduler/schedule.hpp"

#include <algorithm>
#include <limits>
#include <set>

namespace platehand::fsm::scheduler {

double ScheduleResult::plates_per_hour() const noexcept {
  return makespan_s > 0 ? 3600.0 * static_cast<double>(plate_in_lab_s.size()) / makespan_s : 0.0;
}

ScheduleResult run_schedule(const LabModel& lab, const Batch& batch, Policy policy) {
  ScheduleResult r;
  LabState state = initial_state(lab, batch);
  r.site_busy_s.assign(lab.sites.size(), 0.0);
  std::vector<double> first_pick(batch.plates.size(), -1.0), last_place(batch.plates.size(), 0.0);
  // Every plate moves once per route step: a bounded loop, whatever the policy does.
  std::size_t moves = 0;
  for (const PlateSpec& p : batch.plates) moves += p.route.size() - 1;
  for (std::size_t k = 0; k <= moves; ++k) {
    const Decision d = next_transfer(lab, batch, state, policy);
    if (d.kind != DecisionKind::kTransfer) {
      r.stop = d.kind;
      break;
    }
    const Transfer& t = d.transfer;
    r.transfers.push_back(t);
    // Less its wait for the plate's run.
    r.robot_busy_s += (t.end_s - t.start_s) - std::max(0.0, t.ready_s - t.arrive_s);
    r.site_busy_s[static_cast<std::size_t>(t.to)] += lab.sites[static_cast<std::size_t>(t.to)].run_s;
    auto& first = first_pick[static_cast<std::size_t>(t.plate)];
    if (first < 0) first = t.pick_start_s;
    last_place[static_cast<std::size_t>(t.plate)] = t.end_s;
    apply(lab, batch, t, state);
  }
  if (r.stop != DecisionKind::kDone && all_done(batch, state)) r.stop = DecisionKind::kDone;
  r.makespan_s = state.now_s;
  // A run at a plate's last site is not waited for (it ends there).
  for (const PlateSpec& p : batch.plates) r.site_busy_s[static_cast<std::size_t>(p.route.back())] -= lab.sites[static_cast<std::size_t>(p.route.back())].run_s;
  for (std::size_t p = 0; p < batch.plates.size(); ++p) r.plate_in_lab_s.push_back(first_pick[p] < 0 ? 0.0 : last_place[p] - first_pick[p]);
  return r;
}

LowerBound lower_bound(const LabModel& lab, const Batch& batch) {
  validate(lab, batch);
  LowerBound b;
  const double visit = lab.visit_s(true);
  const double touch_again = lab.touches(true) ? lab.times.touch_s : 0.0;  // every_visit
  const auto& T = lab.travel_s;
  auto travel = [&](SiteIndex a, SiteIndex c) { return T[static_cast<std::size_t>(a)][static_cast<std::size_t>(c)]; };
  auto run = [&](SiteIndex s) { return lab.sites[static_cast<std::size_t>(s)].run_s; };
  const double pick = lab.pick_total_s(), place = lab.place_total_s();
  // A plate alone, every visit at its cheapest: to the end of each step's place.
  // With one plate in the batch nothing else can have localised a site before it: its
  // first visit to each site touches.
  const bool alone = batch.plates.size() == 1 && lab.localize == LocalizeMode::kOnChange;
  auto place_ends = [&](const PlateSpec& p) {
    std::vector<double> end(p.route.size(), 0.0);
    std::set<SiteIndex> touched;
    auto first_touch = [&](SiteIndex s) { return alone && touched.insert(s).second ? lab.times.touch_s : 0.0; };
    double t = travel(lab.start_site, p.route.front()) + visit + first_touch(p.route.front());
    for (std::size_t k = 1; k < p.route.size(); ++k) {
      t += pick + travel(p.route[k - 1], p.route[k]) + visit + first_touch(p.route[k]) + place;
      end[k] = t;
      // The visit for the next pick may come during the run, its touch only after it.
      if (k + 1 < p.route.size()) t += run(p.route[k]) + touch_again;
    }
    return end;
  };
  // Each plate's place ends, once: the critical path, the sites' heads and tails use them.
  std::vector<std::vector<double>> ends;
  std::size_t longest = 0;
  for (std::size_t p = 0; p < batch.plates.size(); ++p) {
    ends.push_back(place_ends(batch.plates[p]));
    if (ends[p].back() > b.critical_path_s) {
      b.critical_path_s = ends[p].back();
      longest = p;
    }
  }
  // The robot: each transfer at its shortest, one touch per site, the first drive.
  std::set<SiteIndex> sites_used;
  // Into each site: the shortest drive there from anywhere (the diagonal: re-docking where
  // the robot is).
  std::vector<double> shortest_in(lab.sites.size(), std::numeric_limits<double>::infinity());
  for (SiteIndex a = 0; a < lab.site_count(); ++a)
    for (SiteIndex c = 0; c < lab.site_count(); ++c)
      shortest_in[static_cast<std::size_t>(c)] = std::min(shortest_in[static_cast<std::size_t>(c)], travel(a, c));
  for (const PlateSpec& p : batch.plates) {
    for (std::size_t k = 0; k < p.route.size(); ++k) {
      sites_used.insert(p.route[k]);
      // Each transfer: to the plate and its visit, the pick, the drive, the visit, the place.
      if (k > 0)
        b.robot_s += shortest_in[static_cast<std::size_t>(p.route[k - 1])] + visit + pick + travel(p.route[k - 1], p.route[k]) +
                     visit + place;
    }
  }
  if (lab.localize == LocalizeMode::kOnChange) b.robot_s += lab.times.touch_s * static_cast<double>(sites_used.size());
  // Each single-slot site that plates pass through.
  b.site_s.assign(lab.sites.size(), 0.0);
  for (SiteIndex x = 0; x < lab.site_count(); ++x) {
    if (lab.sites[static_cast<std::size_t>(x)].capacity != 1) continue;
    int visits = 0;
    double head = std::numeric_limits<double>::infinity(), tail = head;
    std::set<SiteIndex> before, after;
    for (std::size_t i = 0; i < batch.plates.size(); ++i) {
      const PlateSpec& p = batch.plates[i];
      const std::vector<double>& end = ends[i];
      for (std::size_t k = 1; k + 1 < p.route.size(); ++k) {
        if (p.route[k] != x) continue;
        ++visits;
        head = std::min(head, end[k]);
        tail = std::min(tail, end.back() - end[k] - run(x));
        before.insert(p.route[k - 1]);
        after.insert(p.route[k + 1]);
      }
    }
    if (visits == 0) continue;
    // The turnaround between two runs: (every_visit: touch X again,) pick the one that
    // ran, carry it to its next site, fetch the next plate where it waits, bring it here.
    double turnaround = std::numeric_limits<double>::infinity();
    for (const SiteIndex s : after)
      for (const SiteIndex q : before) {
        const double fetch = travel(s, q) + visit;
        turnaround = std::min(turnaround, touch_again + pick + travel(x, s) + visit + place + fetch + pick + travel(q, x) + visit + place);
      }
    b.site_s[static_cast<std::size_t>(x)] = head + visits * run(x) + (visits - 1) * turnaround + tail;
  }
  b.makespan_s = b.critical_path_s;
  b.binding = batch.plates.empty() ? std::string("plate critical path") : "plate " + batch.plates[longest].id;
  if (b.robot_s > b.makespan_s) {
    b.makespan_s = b.robot_s;
    b.binding = "robot";
  }
  for (std::size_t x = 0; x < lab.sites.size(); ++x)
    if (b.site_s[x] > b.makespan_s) {
      b.makespan_s = b.site_s[x];
      b.binding = "site " + lab.sites[x].name;
    }
  return b;
}

}  // namespace platehand::fsm::scheduler
