#pragma once
// The scheduler's lab from lab.yaml: one site per station (its instrument's kind, slots
// and run time), travel between the stations' waypoints at the base's speed, and the
// protocol as a plate's route. Non-RT; throws std::invalid_argument naming what is wrong.
#include <optional>
#include <string>

#include "config/lab_config.hpp"
#include "fsm/scheduler/lab_model.hpp"

namespace platehand::fsm::scheduler {

// `localize`: the lab's own (lab.yaml `localize`) unless given.
LabModel lab_model(const config::LabConfig& lab, const ActionTimes& times, std::optional<LocalizeMode> localize = std::nullopt);

// The protocol's stations in order: where its first pick is, then each place. A run step
// at a station makes the instrument's run_s that site's run time.
std::vector<SiteIndex> protocol_route(const config::LabConfig& lab, const LabModel& model);

// `count` copies of the protocol's route, ids P001, P002, ...
Batch protocol_batch(const config::LabConfig& lab, const LabModel& model, int count);

}  // namespace platehand::fsm::scheduler
