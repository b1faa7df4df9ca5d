// Same seed, same inputs: identical streamed trace.
#include <cstring>

#include <gtest/gtest.h>

#include "config/robot_config.hpp"
#include "tools/session/sim_touch_session.hpp"

namespace platehand {
namespace {

// FNV-1a over the bytes of every streamed field.
struct TraceHash {
  std::uint64_t h = 1469598103934665603ULL;
  void add(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ULL;
  }
  void add(const hal::ArmState& s) {
    add(&s.header.stamp_ns, sizeof s.header.stamp_ns);
    add(&s.header.sequence, sizeof s.header.sequence);
    add(s.T_base_tcp.matrix().data(), sizeof(double) * 16);
    add(s.tcp_twist.data(), sizeof(double) * 6);
    add(&s.active_mode, sizeof s.active_mode);
  }
};

std::uint64_t trace_of(std::uint64_t seed) {
  const config::RobotConfig cfg = config::default_robot_config();
  app::SimTouchSession session(cfg, seed);
  TraceHash hash;
  session.on_cycle = [&](const hal::ArmState& s, const hal::ForceTorqueState& ft) {
    hash.add(s);
    hash.add(ft.wrench_sensor.data(), sizeof(double) * 6);
  };
  const auto& box = session.box(0);
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d n = i % 2 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d p = box.T_world_box * n.cwiseProduct(box.half_extents_m);
    session.touch(p, n, 0.008, 0.010);
  }
  return hash.h;
}

TEST(Determinism, SameSeedGivesIdenticalStreamedTrace) {
  EXPECT_EQ(trace_of(42), trace_of(42));
  EXPECT_NE(trace_of(42), trace_of(43));
}

}  // namespace
}  // namespace platehand
