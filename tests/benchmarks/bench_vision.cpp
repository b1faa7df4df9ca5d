// Marker detection + pose at 640x480: full frame against ROI tracking (refine the last
// corners and check the bits), for AprilTag 36h11 and for STag HD21 (with and without its
// disc refinement). Run: build/bin/bench_vision
#include <benchmark/benchmark.h>

#include "drivers/sim/render/sim_camera.hpp"
#include "geometry/marker/marker_detector.hpp"

namespace platehand {
namespace {

geometry::marker::DetectorOptions options_for(const std::string& dictionary, bool ellipse = true) {
  geometry::marker::DetectorOptions o;
  o.dictionary = dictionary;
  o.stag.ellipse_refinement = ellipse;
  return o;
}

struct Scene {
  drivers::sim_camera::SimCameraParams params;
  cv::Mat image;
  geometry::marker::MarkerDetector detector;
  std::map<int, double> sizes{{3, 0.04}};
  explicit Scene(const std::string& dictionary = "apriltag_36h11", bool ellipse = true)
      : detector(options_for(dictionary, ellipse)) {
    drivers::sim_camera::SimCameraRenderer renderer(params, 1);
    Eigen::Matrix3d R;
    R << 1, 0, 0, 0, -1, 0, 0, 0, -1;
    const geometry::Pose T_world_cam = geometry::make_pose(R, Eigen::Vector3d(0.01, 0.01, 0.35)) *
                                       geometry::make_pose_rpy(0, 0, 0, 0.1, -0.05, 0.5);
    renderer.render(T_world_cam, {drivers::sim_camera::make_marker_plane(dictionary, 3, 0.04, geometry::Pose::Identity())},
                    {}, image);
  }
};

void BM_DetectFullFrame(benchmark::State& state) {
  Scene s;
  for (auto _ : state) benchmark::DoNotOptimize(s.detector.detect(s.image, s.params.camera, s.sizes));
}
void BM_DetectRoiTracked(benchmark::State& state) {
  Scene s;
  const auto first = s.detector.detect(s.image, s.params.camera, s.sizes);
  if (first.empty()) {
    state.SkipWithError("marker not found");
    return;
  }
  for (auto _ : state) benchmark::DoNotOptimize(s.detector.track(s.image, s.params.camera, s.sizes, first));
}
void BM_StagDetectFullFrame(benchmark::State& state) {
  Scene s("stag_hd21", state.range(0) != 0);
  if (s.detector.detect(s.image, s.params.camera, s.sizes).empty()) {
    state.SkipWithError("marker not found");
    return;
  }
  for (auto _ : state) benchmark::DoNotOptimize(s.detector.detect(s.image, s.params.camera, s.sizes));
}
void BM_StagDetectRoiTracked(benchmark::State& state) {
  Scene s("stag_hd21");
  const auto first = s.detector.detect(s.image, s.params.camera, s.sizes);
  if (first.empty()) {
    state.SkipWithError("marker not found");
    return;
  }
  for (auto _ : state) benchmark::DoNotOptimize(s.detector.track(s.image, s.params.camera, s.sizes, first));
}
BENCHMARK(BM_DetectFullFrame)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_DetectRoiTracked)->Unit(benchmark::kMicrosecond);
// Argument: 1 with the disc refinement (the default), 0 the square's pose alone.
BENCHMARK(BM_StagDetectFullFrame)->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_StagDetectRoiTracked)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace platehand
