// The endpoint refuses a link it could never make, naming the field, before any thread
// starts. (Its life on a broker is tests/drivers/vda5050/mqtt_peer_test.py.)
#include "drivers/vda5050/agv_endpoint.hpp"

#include <gtest/gtest.h>

namespace platehand::drivers::vda5050 {
namespace {

class NoActuator : public AgvActuator {
 public:
  void start(const AgvStep&) override {}
  void stop_running() override {}
};

std::string refusal(MqttLinkConfig link, AgvIdentity id = {"uagv", "platehand", "r1"}, double state_interval_s = 30.0) {
  NoActuator actuator;
  try {
    AgvEndpoint endpoint(std::move(link), std::move(id), {}, {}, actuator, {}, state_interval_s);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

MqttLinkConfig broker(std::string uri) {
  MqttLinkConfig l;
  l.broker_uri = std::move(uri);
  return l;
}

TEST(AgvEndpoint, RefusesALinkItCouldNeverMakeNamingTheField) {
  EXPECT_EQ(refusal(broker("tcp://127.0.0.1:1883")), "");
  EXPECT_NE(refusal(broker("mqtt://broker:1883")).find("must start with tcp:// or ssl://"), std::string::npos);
  EXPECT_NE(refusal(broker("tcp://broker")).find("give the port"), std::string::npos);
  MqttLinkConfig tls = broker("tcp://broker:1883");
  tls.ca_file = "/etc/hostname";
  EXPECT_NE(refusal(tls).find("fleet ca_file: TLS files need an ssl:// broker"), std::string::npos);
  tls.broker_uri = "ssl://broker:8883";
  tls.ca_file = "/nonexistent/ca.pem";
  EXPECT_NE(refusal(tls).find("fleet ca_file '/nonexistent/ca.pem' is not a file"), std::string::npos);
  tls.ca_file = "/etc/hostname";
  tls.cert_file = "/etc/hostname";
  EXPECT_NE(refusal(tls).find("give both or neither"), std::string::npos);
  MqttLinkConfig keepalive = broker("tcp://broker:1883");
  keepalive.keepalive_s = 0.2;
  EXPECT_NE(refusal(keepalive).find("keepalive_s"), std::string::npos);
  EXPECT_NE(refusal(broker("tcp://broker:1883"), {"uagv", "platehand", "r1"}, 31.0).find("(0, 30]"), std::string::npos);
  EXPECT_NE(refusal(broker("tcp://broker:1883"), {"uagv", "plate/hand", "r1"}).find("manufacturer 'plate/hand' holds '/'"),
            std::string::npos);
  EXPECT_NE(refusal(broker("tcp://broker:1883"), {"uagv", "platehand", ""}).find("serialNumber '' is empty"), std::string::npos);
}

TEST(AgvEndpoint, NamesItsTopicsAndStartsDisconnected) {
  NoActuator actuator;
  AgvEndpoint endpoint(broker("tcp://127.0.0.1:1"), {"uagv", "platehand", "r7"}, {}, {}, actuator, {});
  EXPECT_EQ(endpoint.topic(Topic::kOrder), "uagv/v2/platehand/r7/order");
  EXPECT_EQ(endpoint.topic(Topic::kConnection), "uagv/v2/platehand/r7/connection");
  EXPECT_FALSE(endpoint.health().link.connected);
  EXPECT_EQ(endpoint.order_state().phase, OrderPhase::kIdle);
}

}  // namespace
}  // namespace platehand::drivers::vda5050
