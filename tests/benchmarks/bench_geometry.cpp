// Geometry costs: the six-point solve (study and joint), the N-point solve with its
// outlier search, the 15-pose hand-eye solve, one trajectory evaluation, and the motion
// planner's collision checks (checks/s for a typical transfer segment).
// Run: build/bin/bench_geometry
#include <random>

#include <benchmark/benchmark.h>

#include "geometry/cell_planner.hpp"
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
// A typical transfer segment: R1's probe and wrist swept across an instrument of four
// boxes, with R2 (gripper and plate) standing by: one check_segment call.
void BM_PlannerSegmentCheck(benchmark::State& state) {
  const Eigen::Matrix3d down = Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  CellPlanner cell;
  for (int i = 0; i < 4; ++i)
    cell.add_box({"box", Eigen::Isometry3d(Eigen::Translation3d(0.5 + 0.05 * i, 0.0, 0.05 + 0.02 * i)), Eigen::Vector3d(0.08, 0.1, 0.05)});
  ArmBody r1, r2;
  r1.parts.push_back({Eigen::Isometry3d(Eigen::Translation3d(0, 0, -0.025)), Eigen::Vector3d(0.005, 0.005, 0.025)});
  r1.parts.push_back({Eigen::Isometry3d(Eigen::Translation3d(0, 0, -0.12)), Eigen::Vector3d(0.045, 0.045, 0.07)});
  r2.parts.push_back({Eigen::Isometry3d(Eigen::Translation3d(0, 0, -0.057)), Eigen::Vector3d(0.03, 0.07, 0.05)});
  r2.parts.push_back({Eigen::Isometry3d::Identity(), Eigen::Vector3d(0.064, 0.043, 0.007)});
  cell.add_arm("R2", r2, make_pose(down, Eigen::Vector3d(0.3, -0.2, 0.45)));
  const Eigen::Isometry3d a = make_pose(down, Eigen::Vector3d(0.3, 0.2, 0.45)), b = make_pose(down, Eigen::Vector3d(0.55, 0.05, 0.30));
  std::int64_t checks = 0;
  for (auto _ : state) {
    const SegmentCheck c = cell.check_segment(r1, a, b);
    checks += c.checks;
    benchmark::DoNotOptimize(c.clear);
  }
  state.counters["checks/s"] = benchmark::Counter(static_cast<double>(checks), benchmark::Counter::kIsRate);
  state.counters["checks/segment"] = static_cast<double>(checks) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_PlannerSegmentCheck);
BENCHMARK(BM_SixPointStudy);
BENCHMARK(BM_SixPointJoint);
BENCHMARK(BM_TenPointWithOutlierSearch);
BENCHMARK(BM_HandEye15Poses)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TrajectoryEvaluate);

}  // namespace
}  // namespace platehand::geometry
