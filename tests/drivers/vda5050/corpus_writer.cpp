// Writes every kind of message platehand's VDA 5050 side sends, as it sends them, one JSON
// file per message (<subtopic>-<n>.json) into the folder given: the AGV's state through an
// order, a pause, a cancel, rejections and failures; connection in its three states; the
// factsheet; visualization; and the orders and instant actions the tests send as a master
// control. schema_peer.py checks each against the official schemas.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "drivers/vda5050/agv_order_fsm.hpp"
#include "tests/drivers/vda5050/vda5050_fixtures.hpp"

namespace v = platehand::drivers::vda5050;
namespace vt = platehand::drivers::vda5050::testing;

namespace {

class Corpus {
 public:
  explicit Corpus(std::filesystem::path dir) : dir_(std::move(dir)) {}
  void write(v::Topic topic, const nlohmann::json& j) {
    const std::string name = std::string(v::to_string(topic)) + "-" + std::to_string(count_[topic]++) + ".json";
    std::ofstream(dir_ / name) << j.dump(2) << "\n";
  }
  v::Header header(v::Topic topic) {
    v::Header h;
    h.header_id = header_ids_[topic]++;
    h.timestamp = v::iso8601_utc(1'798'107'845'000'000'000 + static_cast<std::int64_t>(h.header_id) * 250'000'000);
    h.manufacturer = "platehand";
    h.serial_number = "r1";
    return h;
  }

 private:
  std::filesystem::path dir_;
  std::map<v::Topic, int> count_;
  std::map<v::Topic, std::uint32_t> header_ids_;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUTPUT_DIR\n", argv[0]);
    return 2;
  }
  std::filesystem::create_directories(argv[1]);
  Corpus corpus(argv[1]);
  const v::AgvCapabilities caps = vt::lab_stations();
  v::AgvOrderState s;
  const auto publish = [&](const v::AgvOrderState& st) {
    v::State report = st.report;
    report.header = corpus.header(v::Topic::kState);
    report.agv_position = v::AgvPosition{1.2, -0.4, 0.3, "lab", true, 0.95, 0.05};
    report.velocity = v::Velocity{0.0, 0.0, 0.0};
    report.battery_state = {81.0, false, 48.2};
    corpus.write(v::Topic::kState, v::to_json(report));
  };
  const auto feed = [&](const v::AgvEvent& e) {
    if (const auto* o = std::get_if<v::OrderReceived>(&e)) corpus.write(v::Topic::kOrder, v::to_json(o->order));
    if (const auto* i = std::get_if<v::InstantActionsReceived>(&e)) corpus.write(v::Topic::kInstantActions, v::to_json(i->actions));
    const auto r = v::step(s, e, caps);
    s = r.state;
    publish(s);
    if (r.outputs.publish_factsheet) {
      v::FactsheetInfo f;
      f.header = corpus.header(v::Topic::kFactsheet);
      corpus.write(v::Topic::kFactsheet, v::to_json(f));
    }
  };
  for (const auto state : {v::ConnectionState::kOnline, v::ConnectionState::kOffline, v::ConnectionState::kConnectionBroken})
    corpus.write(v::Topic::kConnection, v::to_json(v::Connection{corpus.header(v::Topic::kConnection), state}));
  publish(s);  // idle, nothing known
  feed(v::InstantActionsReceived{vt::instant(v::action_type::kFactsheetRequest, "f1")});
  feed(v::InstantActionsReceived{vt::instant(v::action_type::kCancelOrder, "c0")});  // noOrderToCancel
  feed(v::MessageMalformed{"order", "order.nodes: must be an array", 3u});
  feed(v::OrderReceived{vt::order("o0", 0, {{"centrifuge", {vt::pick("x1", "P1")}}})});  // orderError
  v::Order o = vt::order("o1", 0, {{"hotel", {}}, {"pipetting", {vt::pick("a1", "P1")}}, {"sealer", {vt::drop("a2", "P1")}},
                                   {"reader", {}, false}});
  o.nodes[1].position = v::NodePosition{2.0, 1.0, 0.0, 0.1, 0.05, "lab"};
  feed(v::OrderReceived{o});
  feed(v::InstantActionsReceived{vt::instant(v::action_type::kStartPause, "p1")});
  feed(v::StepEnded{"a1", true, "P1", "placement 1", false});
  feed(v::InstantActionsReceived{vt::instant(v::action_type::kStopPause, "p2")});
  feed(v::StepEnded{"a2", true, std::nullopt, "placement 1", false});
  feed(v::OrderReceived{vt::order("o1", 1, {{"sealer", {}}, {"reader", {vt::pick("a3", "P1")}}}, 4)});
  feed(v::InstantActionsReceived{vt::instant(v::action_type::kCancelOrder, "c1")});
  feed(v::StepEnded{"a3", false, "P1", "stopped by request", false});
  feed(v::OrderReceived{vt::order("o2", 0, {{"reader", {vt::drop("b1", "P1")}}})});
  feed(v::StepEnded{"b1", false, std::nullopt, "custody unknown after a lost grip", true});
  feed(v::FaultCleared{});
  feed(v::InstantActionsReceived{vt::instant("startCharging", "x2")});
  v::Visualization viz{corpus.header(v::Topic::kVisualization), v::AgvPosition{1.0, 2.0, -3.1, "lab", true, std::nullopt, std::nullopt},
                       v::Velocity{0.2, 0.0, 0.1}};
  corpus.write(v::Topic::kVisualization, v::to_json(viz));
  corpus.write(v::Topic::kVisualization, v::to_json(v::Visualization{corpus.header(v::Topic::kVisualization), std::nullopt, std::nullopt}));
  return 0;
}
