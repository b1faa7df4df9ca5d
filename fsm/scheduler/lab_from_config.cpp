#include "fsm/scheduler/lab_from_config.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace platehand::fsm::scheduler {

LabModel lab_model(const config::LabConfig& lab, const ActionTimes& times, std::optional<LocalizeMode> localize) {
  LabModel m;
  m.times = times;
  m.localize = localize.value_or(lab.localize);
  if (!(lab.base.speed_mps > 0)) throw std::invalid_argument("base.speed_mm_s must be above 0");
  for (const config::StationConfig& st : lab.stations) {
    const config::InstrumentConfig& ins = lab.instrument(st.instrument);
    Site s;
    s.name = st.name;
    s.kind = ins.kind == config::InstrumentKind::kStorage   ? SiteKind::kStorage
             : ins.kind == config::InstrumentKind::kDiscard ? SiteKind::kDiscard
                                                            : SiteKind::kProcessor;
    s.capacity = ins.slots;
    m.sites.push_back(s);
  }
  for (const config::ProtocolStep& step : lab.protocol)
    if (step.action == config::StepAction::kRun) {
      const SiteIndex i = m.site(step.station);
      m.sites[static_cast<std::size_t>(i)].run_s = lab.instrument(lab.station(step.station).instrument).run_s;
    }
  const std::size_t n = lab.stations.size();
  m.travel_s.assign(n, std::vector<double>(n, 0.0));
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = 0; b < n; ++b) {
      const Eigen::Vector3d d = lab.stations[a].T_map_waypoint.translation() - lab.stations[b].T_map_waypoint.translation();
      m.travel_s[a][b] = a == b ? times.redock_drive_s : d.head<2>().norm() / lab.base.speed_mps + times.drive_overhead_s;
    }
  m.start_site = 0;
  for (std::size_t i = 0; i < m.sites.size(); ++i)
    if (m.sites[i].kind == SiteKind::kStorage) {
      m.start_site = static_cast<SiteIndex>(i);
      break;
    }
  return m;
}

std::vector<SiteIndex> protocol_route(const config::LabConfig& lab, const LabModel& model) {
  std::vector<SiteIndex> route;
  bool holding = false;
  for (std::size_t k = 0; k < lab.protocol.size(); ++k) {
    const config::ProtocolStep& step = lab.protocol[k];
    const SiteIndex site = model.site(step.station);
    const std::string where = "protocol[" + std::to_string(k) + "]";
    if (step.action == config::StepAction::kPick) {
      if (holding) throw std::invalid_argument(where + ": a pick while the robot holds the plate");
      if (route.empty()) route.push_back(site);
      else if (route.back() != site) throw std::invalid_argument(where + ": a pick where the plate is not");
      holding = true;
    } else if (step.action == config::StepAction::kPlace) {
      if (!holding) throw std::invalid_argument(where + ": a place with no plate in hand");
      route.push_back(site);
      holding = false;
    }
  }
  if (holding) throw std::invalid_argument("protocol: it ends with the plate in hand");
  if (route.size() < 2) throw std::invalid_argument("protocol: a plate's route needs a pick and a place");
  return route;
}

Batch protocol_batch(const config::LabConfig& lab, const LabModel& model, int count) {
  if (count < 1) throw std::invalid_argument("a batch needs at least one plate");
  Batch b;
  const std::vector<SiteIndex> route = protocol_route(lab, model);
  for (int i = 1; i <= count; ++i) {
    char id[16];
    std::snprintf(id, sizeof(id), "P%03d", i);
    b.plates.push_back({id, route});
  }
  return b;
}

}  // namespace platehand::fsm::scheduler
