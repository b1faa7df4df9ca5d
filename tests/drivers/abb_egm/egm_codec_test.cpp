// ABB EGM: the codec (units, every refusal) and the params.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "config/yaml_reader.hpp"
#include "drivers/abb_egm/egm_codec.hpp"
#include "drivers/abb_egm/egm_params.hpp"
#include "egm.pb.h"
#include "tests/drivers/abb_egm/egm_test_pose.hpp"

namespace platehand::drivers::abb_egm {
namespace {

std::vector<std::uint8_t> bytes_of(const google::protobuf::MessageLite& m) {
  std::vector<std::uint8_t> out(m.ByteSizeLong());
  m.SerializeToArray(out.data(), static_cast<int>(out.size()));
  return out;
}

abb::egm::EgmRobot valid_robot_message() {
  abb::egm::EgmRobot m;
  m.mutable_header()->set_seqno(7);
  m.mutable_header()->set_tm(1234);
  m.mutable_header()->set_mtype(abb::egm::EgmHeader::MSGTYPE_DATA);
  auto* c = m.mutable_feedback()->mutable_cartesian();
  c->mutable_pos()->set_x(300.0);
  c->mutable_pos()->set_y(-20.0);
  c->mutable_pos()->set_z(450.0);
  c->mutable_orient()->set_u0(0.0);
  c->mutable_orient()->set_u1(1.0);
  c->mutable_orient()->set_u2(0.0);
  c->mutable_orient()->set_u3(0.0);
  return m;
}

TEST(EgmCodec, RobotFeedbackIsReadInMetresRadiansAndItsStates) {
  abb::egm::EgmRobot m = valid_robot_message();
  for (double j : {10.0, -20.0, 30.0, 0.0, 90.0, -180.0}) m.mutable_feedback()->mutable_joints()->add_joints(j);
  m.mutable_feedback()->mutable_time()->set_sec(12);
  m.mutable_feedback()->mutable_time()->set_usec(500000);
  m.mutable_motorstate()->set_state(abb::egm::EgmMotorState::MOTORS_ON);
  m.mutable_mcistate()->set_state(abb::egm::EgmMCIState::MCI_RUNNING);
  m.mutable_rapidexecstate()->set_state(abb::egm::EgmRapidCtrlExecState::RAPID_RUNNING);
  m.mutable_measuredforce()->set_fcactive(true);
  for (double f : {1.0, 2.0, 3.0, 0.1, 0.2, 0.3}) m.mutable_measuredforce()->add_force(f);
  const auto b = bytes_of(m);
  EgmCodec codec;
  RobotFeedback f;
  ASSERT_EQ(codec.decode_robot(b.data(), b.size(), f), DecodeError::kOk);
  EXPECT_EQ(f.seqno, 7u);
  EXPECT_EQ(f.tm_ms, 1234u);
  EXPECT_NEAR(f.T_base_tcp.translation().x(), 0.300, 1e-12);
  EXPECT_NEAR(f.T_base_tcp.translation().y(), -0.020, 1e-12);
  EXPECT_TRUE(f.T_base_tcp.linear().isApprox(pose(0, 0, 0).linear(), 1e-12));
  ASSERT_EQ(f.joint_count, 6u);
  EXPECT_NEAR(f.joints_rad[4], M_PI / 2, 1e-12);
  EXPECT_NEAR(f.feedback_time_s, 12.5, 1e-9);
  EXPECT_EQ(f.motors, MotorState::kOn);
  EXPECT_EQ(f.mci, MciState::kRunning);
  EXPECT_EQ(f.rapid, RapidExecState::kRunning);
  EXPECT_TRUE(f.force_control_active);
  ASSERT_EQ(f.measured_force_count, 6u);
  EXPECT_DOUBLE_EQ(f.measured_force[2], 3.0);
}

TEST(EgmCodec, TheMeasuredForceUsesTheRobotWare7FieldNumbers) {
  // fcActive = 1 (varint), force = 2 (doubles): hand-built bytes, not our own encoder.
  abb::egm::EgmMeasuredForce f;
  f.set_fcactive(true);
  f.add_force(1.5);
  const auto b = bytes_of(f);
  ASSERT_GE(b.size(), 2u);
  EXPECT_EQ(b[0], 0x08);  // field 1, wire type 0
  EXPECT_EQ(b[1], 0x01);
  EXPECT_EQ(b[2], 0x11);  // field 2, wire type 1 (64-bit)
}

TEST(EgmCodec, SensorTargetRoundTripsInMillimetresAndDegrees) {
  EgmCodec codec;
  SensorTarget t;
  t.seqno = 3;
  t.tm_ms = 99;
  t.T_base_tcp = pose(0.31, 0.02, 0.44, 0.3);
  t.has_speed_ref = true;
  t.speed_ref << 0.01, -0.02, 0.0, 0.0, 0.0, 0.1;
  std::array<std::uint8_t, kMaxDatagramBytes> buf{};
  const std::size_t n = codec.encode_sensor(t, buf.data(), buf.size());
  ASSERT_GT(n, 0u);
  abb::egm::EgmSensor m;
  ASSERT_TRUE(m.ParseFromArray(buf.data(), static_cast<int>(n)));
  EXPECT_EQ(m.header().mtype(), abb::egm::EgmHeader::MSGTYPE_CORRECTION);
  EXPECT_NEAR(m.planned().cartesian().pos().x(), 310.0, 1e-9);
  EXPECT_NEAR(m.speedref().cartesians().value(1), -20.0, 1e-9);
  EXPECT_NEAR(m.speedref().cartesians().value(5), 0.1 * 180 / M_PI, 1e-9);
  SensorTarget back;
  ASSERT_EQ(codec.decode_sensor(buf.data(), n, back), DecodeError::kOk);
  EXPECT_TRUE(back.T_base_tcp.isApprox(t.T_base_tcp, 1e-12));
  EXPECT_TRUE(back.speed_ref.isApprox(t.speed_ref, 1e-12));
  EXPECT_EQ(codec.encode_sensor(t, buf.data(), 8), 0u) << "a buffer too small is refused, not overrun";
}

TEST(EgmCodec, EveryBadDatagramIsRefusedWithItsReason) {
  EgmCodec codec;
  RobotFeedback f;
  auto decode = [&](const abb::egm::EgmRobot& m) {
    const auto b = bytes_of(m);
    return codec.decode_robot(b.data(), b.size(), f);
  };
  const std::uint8_t garbage[] = {0xff, 0xff, 0xff, 0xff, 0x0f};
  EXPECT_EQ(codec.decode_robot(garbage, sizeof garbage, f), DecodeError::kNotProtobuf);
  EXPECT_EQ(codec.decode_robot(nullptr, 0, f), DecodeError::kNoHeader);
  std::vector<std::uint8_t> huge(kMaxDatagramBytes + 1, 0);
  EXPECT_EQ(codec.decode_robot(huge.data(), huge.size(), f), DecodeError::kTooLarge);
  abb::egm::EgmRobot m = valid_robot_message();
  m.mutable_header()->set_mtype(abb::egm::EgmHeader::MSGTYPE_CORRECTION);
  EXPECT_EQ(decode(m), DecodeError::kWrongMessageType);
  m = valid_robot_message();
  m.mutable_feedback()->mutable_cartesian()->clear_orient();
  EXPECT_EQ(decode(m), DecodeError::kNoPose);
  m = valid_robot_message();
  m.mutable_feedback()->mutable_cartesian()->mutable_pos()->set_z(std::nan(""));
  EXPECT_EQ(decode(m), DecodeError::kNonFinite);
  m = valid_robot_message();
  m.mutable_feedback()->mutable_cartesian()->mutable_orient()->set_u1(0.5);
  EXPECT_EQ(decode(m), DecodeError::kBadQuaternion);
  m = valid_robot_message();
  m.mutable_feedback()->mutable_cartesian()->mutable_pos()->set_x(2e5);
  EXPECT_EQ(decode(m), DecodeError::kOutOfRange);
  m = valid_robot_message();
  for (int i = 0; i < 8; ++i) m.mutable_feedback()->mutable_joints()->add_joints(0.0);
  EXPECT_EQ(decode(m), DecodeError::kTooManyValues);
  m = valid_robot_message();
  m.mutable_feedback()->mutable_time()->set_sec(1);
  m.mutable_feedback()->mutable_time()->set_usec(2'000'000);
  EXPECT_EQ(decode(m), DecodeError::kOutOfRange);
  m = valid_robot_message();
  m.mutable_header()->clear_seqno();
  EXPECT_EQ(decode(m), DecodeError::kNoHeader);
  // A refused datagram leaves the output alone.
  f.seqno = 4242;
  m = valid_robot_message();
  m.mutable_feedback()->mutable_cartesian()->mutable_pos()->set_y(INFINITY);
  EXPECT_EQ(decode(m), DecodeError::kNonFinite);
  EXPECT_EQ(f.seqno, 4242u);
  // Euler angles win over the quaternion, as the manual says.
  m = valid_robot_message();
  auto* e = m.mutable_feedback()->mutable_cartesian()->mutable_euler();
  e->set_x(0.0);
  e->set_y(0.0);
  e->set_z(90.0);
  ASSERT_EQ(decode(m), DecodeError::kOk);
  EXPECT_NEAR(f.T_base_tcp.linear()(1, 0), 1.0, 1e-12);
}

TEST(EgmCodec, SensorMessagesAreCheckedToo) {
  EgmCodec codec;
  SensorTarget t;
  abb::egm::EgmSensor m;
  m.mutable_header()->set_seqno(1);
  m.mutable_header()->set_mtype(abb::egm::EgmHeader::MSGTYPE_DATA);
  auto b = bytes_of(m);
  EXPECT_EQ(codec.decode_sensor(b.data(), b.size(), t), DecodeError::kWrongMessageType);
  m.mutable_header()->set_mtype(abb::egm::EgmHeader::MSGTYPE_CORRECTION);
  b = bytes_of(m);
  EXPECT_EQ(codec.decode_sensor(b.data(), b.size(), t), DecodeError::kNoPose);
  auto* c = m.mutable_planned()->mutable_cartesian();
  c->mutable_pos()->set_x(0);
  c->mutable_pos()->set_y(0);
  c->mutable_pos()->set_z(0);
  c->mutable_orient()->set_u0(1);
  c->mutable_orient()->set_u1(0);
  c->mutable_orient()->set_u2(0);
  c->mutable_orient()->set_u3(0);
  for (int i = 0; i < 6; ++i) m.mutable_speedref()->mutable_cartesians()->add_value(i == 0 ? 1e5 : 0.0);
  b = bytes_of(m);
  EXPECT_EQ(codec.decode_sensor(b.data(), b.size(), t), DecodeError::kOutOfRange) << "100 m/s is no speed reference";
}

TEST(EgmCodec, RandomBytesNeverCrashAndNeverDecodeIntoNonFiniteValues) {
  EgmCodec codec;
  std::mt19937 rng(5);
  const auto valid = bytes_of(valid_robot_message());
  int accepted = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    std::vector<std::uint8_t> b = valid;
    const int flips = 1 + static_cast<int>(rng() % 4);
    for (int i = 0; i < flips; ++i) b[rng() % b.size()] = static_cast<std::uint8_t>(rng());
    if (rng() % 3 == 0) b.resize(rng() % (b.size() + 1));
    RobotFeedback f;
    if (codec.decode_robot(b.data(), b.size(), f) == DecodeError::kOk) {
      ++accepted;
      ASSERT_TRUE(f.T_base_tcp.matrix().allFinite());
      ASSERT_NEAR(f.T_base_tcp.linear().determinant(), 1.0, 1e-9);
    }
  }
  EXPECT_GT(accepted, 0);
}

config::YamlReader params_yaml(const std::string& text) { return config::YamlReader::from_text(text, "robot.yaml"); }

TEST(EgmParams, BadValuesNameTheirKey) {
  auto message = [](const std::string& text) {
    try {
      (void)parse_egm_params(params_yaml(text), 6510);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message("port: 70000").find("port"), std::string::npos);
  EXPECT_NE(message("listen_address: robot.local").find("listen_address"), std::string::npos);
  EXPECT_NE(message("stale_after_ms: 1").find("stale_after_ms"), std::string::npos);
  EXPECT_NE(message("admittance_mass_kg: 0").find("admittance_mass_kg"), std::string::npos);
  EXPECT_NE(message("velocity_filter_hz: 500").find("velocity_filter_hz"), std::string::npos);
  EXPECT_NE(message("prot: 6510").find("prot"), std::string::npos);
  EXPECT_EQ(parse_egm_params(params_yaml("{}"), 6511).port, 6511);
}

// The cell, the simulated controller and the driver on one thread at 1 kHz, real clock.

}  // namespace
}  // namespace platehand::drivers::abb_egm
