// The master control's work per robot state message (issue 25's "20 robots at 1 Hz"): the
// VDA 5050 state decoded from its JSON, read as a report, and stepped through the master's
// decisions, on a fleet of 20 robots with 12 plates of the built-in lab's protocol queued
// (48 transfers; the one-site pipetting station lets one go out first, so one robot has an
// order and reports its pick done). MQTT's own work (Paho, the socket) is not in it.
// The counter cpu_s_per_s_20robots_1Hz is the CPU seconds per second that 20 such
// messages a second take (Google Benchmark prints it as a time: 356us is 0.036 % of a
// core); the bound is 5 % (0.05 s per s).
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "config/batch_config.hpp"
#include "config/lab_config.hpp"
#include "drivers/vda5050/vda5050_messages.hpp"
#include "fsm/fleet/fleet_master.hpp"
#include "tools/fleet/fleet_link.hpp"

namespace {
namespace ff = platehand::fsm::fleet;
namespace v = platehand::drivers::vda5050;
namespace pf = platehand::tools::fleet;

struct Fleet {
  ff::FleetConfig config;
  ff::FleetState state;
  std::string robot, payload;
};

Fleet mid_batch(int robots) {
  const auto lab = platehand::config::default_lab_config();
  const auto batch = platehand::config::protocol_batch_config(lab, 12);
  std::vector<std::string> ids;
  for (int i = 0; i < robots; ++i) ids.push_back("r" + std::to_string(i + 1));
  Fleet f{pf::fleet_config(lab, batch, ids), {}, {}, {}};
  f.state = ff::initial_fleet_state(f.config);
  f.state = ff::step(f.state, ff::TransfersRequested{pf::transfers_of(lab, batch), 0.0}, f.config).state;
  for (int i = 0; i < robots; ++i) {
    ff::RobotReport online{ids[static_cast<std::size_t>(i)], 1.0, "", ff::StepProgress::kNotDone, ff::StepProgress::kNotDone,
                           std::nullopt, "storage", ""};
    f.state = ff::step(f.state, online, f.config).state;
  }
  // The message: a robot with an order reports its pick finished and its drop running.
  for (const auto& r : f.state.robots)
    if (!r.order_id.empty()) {
      f.robot = r.id;
      break;
    }
  std::string order;
  for (const auto& r : f.state.robots)
    if (r.id == f.robot) order = r.order_id;
  v::State s;
  s.header.header_id = 41;
  s.header.timestamp = v::iso8601_utc(1'798'000'000'000'000'000);
  s.header.manufacturer = "platehand";
  s.header.serial_number = f.robot;
  s.order_id = order;
  s.last_node_id = "storage";
  s.node_states.push_back({"pipetting_station", 2, "", true});
  s.edge_states.push_back({"storage-pipetting_station", 1, "", true});
  s.loads.push_back({"P001", v::kLoadTypeMicroplate, "R2"});
  s.action_states.push_back({order + ".pick", v::action_type::kPick, "", v::ActionStatus::kFinished, "placement 1"});
  s.action_states.push_back({order + ".drop", v::action_type::kDrop, "", v::ActionStatus::kRunning, ""});
  s.action_states.push_back({order + ".run", v::action_type::kRun, "", v::ActionStatus::kWaiting, ""});
  s.agv_position = v::AgvPosition{1.5, 0.4, 0.1, "map", true, std::nullopt, 0.05};
  s.battery_state = {86.0, false, std::nullopt};
  f.payload = v::to_json(s).dump();
  return f;
}

void BM_MasterStateMessage(benchmark::State& state) {
  const Fleet f = mid_batch(static_cast<int>(state.range(0)));
  if (f.robot.empty()) {
    state.SkipWithError("no robot got an order");
    return;
  }
  {
    const auto check = ff::step(f.state, pf::report_of(f.robot, 10.0, *v::decode_state(f.payload).value), f.config);
    bool picked = false;
    for (const auto& t : check.state.transfers) picked |= t.phase == ff::TransferPhase::kPicked;
    if (!picked) {
      state.SkipWithError("the message does not move its transfer to picked");
      return;
    }
  }
  for (auto _ : state) {
    const auto d = v::decode_state(f.payload);
    const ff::RobotReport report = pf::report_of(f.robot, 10.0, *d.value);
    const ff::FleetStepResult r = ff::step(f.state, report, f.config);
    benchmark::DoNotOptimize(r);
  }
  // iterations / 20 per second, inverted: 20 messages' seconds per second of wall time.
  state.counters["cpu_s_per_s_20robots_1Hz"] =
      benchmark::Counter(static_cast<double>(state.iterations()) / 20.0, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["payload_bytes"] = static_cast<double>(f.payload.size());
}
BENCHMARK(BM_MasterStateMessage)->Arg(20)->ArgName("robots")->Unit(benchmark::kMicrosecond);
}  // namespace
