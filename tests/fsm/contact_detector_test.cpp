#include "fsm/contact_detector.hpp"

#include <random>

#include <gtest/gtest.h>

namespace platehand::fsm {
namespace {

// Synthetic approach along -z: constant speed until the face at z = 0, then a decay to
// zero over `stop_ms` (like Figure 4), then rest.
struct Profile {
  double speed = 0.010;
  double start_z = 0.005;
  double stop_ms = 1.5;
  double face_z = 0.0;
  bool has_face = true;
};

hal::ArmState sample_at(const Profile& p, double t, std::uint64_t seq, std::mt19937_64* rng, double pos_sigma,
                        double vel_sigma) {
  hal::ArmState s;
  s.header.sequence = seq;
  s.header.stamp_ns = static_cast<std::int64_t>(t * 1e9);
  const double t_contact = (p.start_z - p.face_z) / p.speed;
  double z, v;
  if (!p.has_face || t < t_contact) {
    z = p.start_z - p.speed * t;
    v = -p.speed;
  } else {
    const double tau = std::min(t - t_contact, p.stop_ms * 1e-3);
    const double T = p.stop_ms * 1e-3;
    v = -p.speed * (1.0 - tau / T);
    z = p.face_z - p.speed * (tau - tau * tau / (2 * T));
  }
  std::normal_distribution<double> n(0, 1);
  if (rng) {
    z += pos_sigma * n(*rng);
    v += vel_sigma * n(*rng);
  }
  s.T_base_tcp.translation() = Eigen::Vector3d(0, 0, z);
  s.tcp_twist(2) = v;
  return s;
}

struct RunResult {
  DetectorEvent event = DetectorEvent::kNone;
  double t_detect = 0;
  ContactDetector detector;
};

RunResult run(const Profile& p, std::mt19937_64* rng = nullptr, double pos_sigma = 0, double vel_sigma = 0,
        ContactDetectorParams params = {}) {
  RunResult r;
  params.approach_speed_mps = p.speed;
  params.max_travel_m = 0.02;
  r.detector.start(Eigen::Vector3d(0, 0, p.start_z), -Eigen::Vector3d::UnitZ(), params);
  for (int i = 0; i < 5000; ++i) {
    const double t = i * 1e-3;
    r.event = r.detector.update(sample_at(p, t, i + 1, rng, pos_sigma, vel_sigma), hal::Vector6d::Zero());
    if (r.event != DetectorEvent::kNone) {
      r.t_detect = t;
      break;
    }
  }
  return r;
}

TEST(ContactDetector, CleanProfileFindsTheZeroCrossing) {
  Profile p;
  const RunResult r = run(p);
  ASSERT_EQ(r.event, DetectorEvent::kContact);
  EXPECT_EQ(r.detector.via(), ContactVia::kZeroCrossing);
  // The probe stops 7.5 um past the face (speed * T / 2).
  EXPECT_NEAR(r.detector.contact_point().z(), -p.speed * p.stop_ms * 1e-3 / 2, 2e-6);
  const double t_contact = p.start_z / p.speed;
  EXPECT_LE(r.t_detect - t_contact, 0.0035);
}

TEST(ContactDetector, NoisyProfileStaysAccurateAndNeverFiresEarly) {
  std::mt19937_64 rng(11);
  Profile p;
  for (int k = 0; k < 200; ++k) {
    const RunResult r = run(p, &rng, 1.7e-5, 2e-4);
    ASSERT_EQ(r.event, DetectorEvent::kContact);
    EXPECT_GE(r.t_detect, p.start_z / p.speed);        // not before the face
    EXPECT_LT(std::abs(r.detector.contact_point().z()), 1e-4);
  }
}

TEST(ContactDetector, NoFaceWithinTravelIsAMissNeverAPoint) {
  Profile p;
  p.has_face = false;
  const RunResult r = run(p);
  EXPECT_EQ(r.event, DetectorEvent::kMiss);
  EXPECT_GT(r.detector.travel_m(), 0.02);
}

TEST(ContactDetector, NeverArmsWhenTooSlowSoNoiseCannotTrigger) {
  Profile p;
  p.speed = 0.002;  // never reaches 60 % of the 10 mm/s it was told to expect
  ContactDetectorParams params;
  ContactDetector d;
  params.approach_speed_mps = 0.010;
  d.start(Eigen::Vector3d(0, 0, p.start_z), -Eigen::Vector3d::UnitZ(), params);
  for (int i = 0; i < 4000; ++i) {
    hal::ArmState s = sample_at(p, i * 1e-3, i + 1, nullptr, 0, 0);
    EXPECT_NE(d.update(s, hal::Vector6d::Zero()), DetectorEvent::kContact);
  }
  EXPECT_FALSE(d.armed());
}

TEST(ContactDetector, ForceBackstopFiresWhenVelocityNeverDropsToZero) {
  ContactDetectorParams params;
  ContactDetector d;
  d.start(Eigen::Vector3d::Zero(), -Eigen::Vector3d::UnitZ(), params);
  hal::ArmState s;
  s.tcp_twist(2) = -0.01;
  s.header.sequence = 1;
  hal::Vector6d wrench = hal::Vector6d::Zero();
  EXPECT_EQ(d.update(s, wrench), DetectorEvent::kNone);
  wrench(2) = 9.0;  // reaction pushes back along +z, against the approach
  s.header.sequence = 2;
  EXPECT_EQ(d.update(s, wrench), DetectorEvent::kContact);
  EXPECT_EQ(d.via(), ContactVia::kForceBackstop);
}

TEST(ContactDetector, SingleNoisyDipIsDebounced) {
  ContactDetectorParams params;
  params.force_confirm_n = 100.0;  // isolate the debounce
  ContactDetector d;
  d.start(Eigen::Vector3d::Zero(), -Eigen::Vector3d::UnitZ(), params);
  hal::ArmState s;
  for (int i = 0; i < 10; ++i) {
    s.header.sequence = static_cast<std::uint64_t>(i + 1);
    s.tcp_twist(2) = i == 5 ? 0.0 : -0.01;  // one dropout sample
    s.T_base_tcp.translation().z() = -0.00001 * i;
    EXPECT_EQ(d.update(s, hal::Vector6d::Zero()), DetectorEvent::kNone) << i;
  }
}

}  // namespace
}  // namespace platehand::fsm
