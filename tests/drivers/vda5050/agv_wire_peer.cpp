// A VDA 5050 AGV on a broker for the wire test (mqtt_peer_test.py): the real endpoint and
// order state machine, with tools/fleet/scripted_agv.hpp's scripted actuator in place of
// the station executor (each pick, drop or run takes STEP_S seconds; a plate id starting
// "FAIL" fails its pick). SIGTERM or SIGINT: orderly OFFLINE.
//
// usage: agv_wire_peer BROKER_URI SERIAL_NUMBER [STEP_S] [KEEPALIVE_S] [STATION,STATION,...]
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "drivers/vda5050/agv_endpoint.hpp"
#include "tools/fleet/scripted_agv.hpp"

namespace v = platehand::drivers::vda5050;

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s BROKER_URI SERIAL_NUMBER [STEP_S] [KEEPALIVE_S] [STATION,STATION,...]\n", argv[0]);
    return 2;
  }
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  const double step_s = argc > 3 ? std::atof(argv[3]) : 0.3;
  v::MqttLinkConfig link;
  link.broker_uri = argv[1];
  link.keepalive_s = argc > 4 ? std::atof(argv[4]) : 2.0;
  link.reconnect_max_s = 2.0;
  v::AgvIdentity id{"uagv", "platehand", argv[2]};
  v::AgvCapabilities caps{{"pipetting", "sealer", "reader", "hotel"}, "R2"};
  if (argc > 5) {
    caps.stations.clear();
    std::string list = argv[5];
    for (std::size_t at = 0; at <= list.size();) {
      const std::size_t comma = std::min(list.find(',', at), list.size());
      caps.stations.push_back(list.substr(at, comma - at));
      at = comma + 1;
    }
  }
  platehand::tools::fleet::ScriptedActuator actuator(step_s);
  try {
    v::AgvEndpoint endpoint(link, id, caps, v::FactsheetInfo{}, actuator, [] {
      v::AgvSnapshot s;
      s.position = v::AgvPosition{1.0, 0.5, 0.0, "lab", true, 0.9, 0.05};
      s.battery = {80.0, false, 48.0};
      return s;
    }, 5.0);
    actuator.attach(&endpoint);
    endpoint.start();
    while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    actuator.stop_running();  // its last step_ended reaches a live endpoint
    actuator.join();
    endpoint.shutdown();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "agv_wire_peer: %s\n", e.what());
    return 1;
  }
  return 0;
}
