#include "fsm/scheduler/lab_model.hpp"

#include <cmath>
#include <set>
#include <stdexcept>

namespace platehand::fsm::scheduler {

SiteIndex LabModel::find_site(const std::string& name) const noexcept {
  for (std::size_t i = 0; i < sites.size(); ++i)
    if (sites[i].name == name) return static_cast<SiteIndex>(i);
  return -1;
}

SiteIndex LabModel::site(const std::string& name) const {
  const SiteIndex i = find_site(name);
  if (i < 0) throw std::invalid_argument("no site '" + name + "' in the lab");
  return i;
}

namespace {
void require_time(double v, const std::string& what) {
  if (!std::isfinite(v) || v < 0) throw std::invalid_argument(what + " must be a finite time >= 0 s");
}
}  // namespace

void validate(const LabModel& lab, const Batch& batch) {
  const int n = lab.site_count();
  if (n == 0) throw std::invalid_argument("the lab has no sites");
  if (static_cast<int>(lab.travel_s.size()) != n) throw std::invalid_argument("travel_s: one row per site");
  for (int a = 0; a < n; ++a) {
    const Site& s = lab.sites[static_cast<std::size_t>(a)];
    if (s.capacity < 1) throw std::invalid_argument("site '" + s.name + "': capacity must be at least 1");
    require_time(s.run_s, "site '" + s.name + "': run_s");
    if (static_cast<int>(lab.travel_s[static_cast<std::size_t>(a)].size()) != n)
      throw std::invalid_argument("travel_s['" + s.name + "']: one entry per site");
    for (int b = 0; b < n; ++b) require_time(lab.travel_s[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)], "travel_s['" + s.name + "']");
  }
  if (lab.start_site < 0 || lab.start_site >= n) throw std::invalid_argument("start_site is not a site");
  const ActionTimes& t = lab.times;
  require_time(t.dock_s, "times.dock_s");
  require_time(t.marker_look_s, "times.marker_look_s");
  require_time(t.touch_s, "times.touch_s");
  require_time(t.pick_s, "times.pick_s");
  require_time(t.place_s, "times.place_s");
  require_time(t.retract_s, "times.retract_s");
  require_time(t.drive_overhead_s, "times.drive_overhead_s");
  require_time(t.redock_drive_s, "times.redock_drive_s");
  std::set<std::string> ids;
  std::vector<int> starting(static_cast<std::size_t>(n), 0), ending(static_cast<std::size_t>(n), 0);
  for (const PlateSpec& p : batch.plates) {
    const std::string label = "plate '" + p.id + "'";
    if (p.id.empty()) throw std::invalid_argument("a plate without an id (barcode)");
    if (!ids.insert(p.id).second) throw std::invalid_argument(label + ": the id is given twice");
    if (p.route.size() < 2) throw std::invalid_argument(label + ": its route needs a start and at least one more site");
    for (std::size_t k = 0; k < p.route.size(); ++k) {
      if (p.route[k] < 0 || p.route[k] >= n) throw std::invalid_argument(label + ": route step " + std::to_string(k) + " is not a site");
      if (k > 0 && p.route[k] == p.route[k - 1])
        throw std::invalid_argument(label + ": route step " + std::to_string(k) + " stays at '" +
                                    lab.sites[static_cast<std::size_t>(p.route[k])].name + "'");
    }
    ++starting[static_cast<std::size_t>(p.route.front())];
    ++ending[static_cast<std::size_t>(p.route.back())];
  }
  for (int s = 0; s < n; ++s) {
    const Site& site = lab.sites[static_cast<std::size_t>(s)];
    if (starting[static_cast<std::size_t>(s)] > site.capacity)
      throw std::invalid_argument("site '" + site.name + "': " + std::to_string(starting[static_cast<std::size_t>(s)]) +
                                  " plates start there, it has " + std::to_string(site.capacity) + " slot(s)");
    if (ending[static_cast<std::size_t>(s)] > site.capacity)
      throw std::invalid_argument("site '" + site.name + "': " + std::to_string(ending[static_cast<std::size_t>(s)]) +
                                  " plates end there, it has " + std::to_string(site.capacity) + " slot(s)");
  }
}

}  // namespace platehand::fsm::scheduler
