#pragma once
// A Gantt chart of a schedule: one row for the robot and one per processor, each plate in
// its own colour, the time axis in simulated minutes. Non-RT (tools).
#include <string>

#include "fsm/scheduler/schedule.hpp"

namespace platehand::tools {

// Writes the chart as a PNG; throws std::runtime_error naming the path if it cannot.
void write_gantt_png(const std::string& path, const fsm::scheduler::LabModel& lab, const fsm::scheduler::Batch& batch,
                     const fsm::scheduler::ScheduleResult& schedule, const std::string& title);

}  // namespace platehand::tools
