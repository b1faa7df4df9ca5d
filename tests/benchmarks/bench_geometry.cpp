// Geometry costs: the six-point solve (study and joint), the N-point solve with its
// outlier search, the 15-pose hand-eye solve, one trajectory evaluation.
// Run: build/bin/bench_geometry
#include <random>

#include <benchmark/benchmark.h>

#include "geometry/hand_eye.hpp"
#include "geometry/touch_localization.hpp"
#include "geometry/touch_plan.hpp"
#include "geometry/trajectory.hpp"

namespace platehand::geometry {
namespace {

ContactSet contacts(std::array<int, 3> counts, bool with_outlier) {
  TouchPlanSpec spec;
  spec.points_per_face = counts;
  TouchPlan plan;
  plan_corner_touches(make_pose_rpy(0.45, 0.05, 0.25, 0, 0, 0.4), spec, plan);
  ContactSet set;
  std::mt19937_64 rng(1);
  std::normal_distribution<double> n(0, 2e-5);
  for (int i = 0; i < plan.count; ++i) {
    const auto& t = plan.touches[static_cast<std::size_t>(i)];
    set.add({t.face, t.point_ref + t.outward_normal_ref * 0.005 + Eigen::Vector3d(n(rng), n(rng), n(rng)),
             -t.outward_normal_ref});
  }
  if (with_outlier) set.contacts[1].centre -= set.contacts[1].approach * 0.003;
  return set;
}

void BM_SixPointStudy(benchmark::State& state) {
  const ContactSet set = contacts({3, 2, 1}, false);
  for (auto _ : state) benchmark::DoNotOptimize(solve_six_point_study(set));
}
void BM_SixPointJoint(benchmark::State& state) {
  const ContactSet set = contacts({3, 2, 1}, false);
  for (auto _ : state) benchmark::DoNotOptimize(solve_touch_localization(set));
}
void BM_TenPointWithOutlierSearch(benchmark::State& state) {
  const ContactSet set = contacts({4, 3, 3}, true);
  for (auto _ : state) benchmark::DoNotOptimize(solve_touch_localization(set));
}
void BM_HandEye15Poses(benchmark::State& state) {
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-1, 1);
  const Pose X = make_pose_rpy(0.01, 0.06, 0.04, 0.1, -0.05, 0.4), Y = make_pose_rpy(0.5, 0.05, 0.2, 0, 0, 1.0);
  std::vector<HandEyeObservation> obs;
  for (int i = 0; i < 15; ++i) {
    const Pose T_marker_cam = make_pose_rpy(0.1 * u(rng), 0.1 * u(rng), 0.4, kPi + 0.5 * u(rng), 0.5 * u(rng), u(rng));
    obs.push_back({Y * T_marker_cam * X.inverse(), T_marker_cam.inverse() * make_pose_rpy(1e-4, 0, 0, 0.003, 0, 0)});
  }
  for (auto _ : state) benchmark::DoNotOptimize(solve_hand_eye(obs));
}
void BM_TrajectoryEvaluate(benchmark::State& state) {
  CartesianSegment seg;
  seg.plan(make_pose_rpy(0, 0, 0, 0, 0, 0), make_pose_rpy(0.2, 0.1, 0.05, 0.1, 0, 1.0), MotionLimits{});
  double t = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(seg.evaluate(t));
    t += 1e-3;
    if (t > seg.duration()) t = 0;
  }
}
BENCHMARK(BM_SixPointStudy);
BENCHMARK(BM_SixPointJoint);
BENCHMARK(BM_TenPointWithOutlierSearch);
BENCHMARK(BM_HandEye15Poses)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TrajectoryEvaluate);

}  // namespace
}  // namespace platehand::geometry
