// platehand detect: markers and poses in recorded or live frames.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "drivers/opencv_camera/frame_source.hpp"
#include "drivers/sim/render/sim_camera.hpp"
#include "geometry/marker/dictionary_names.hpp"
#include "geometry/marker/marker_detector.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/commands.hpp"

#include "tools/cli/charuco_board.hpp"

namespace platehand::tools {

namespace {
namespace marker = geometry::marker;
using geometry::Pose;

nlohmann::json matrix_mm(const Pose& T) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (int c = 0; c < 4; ++c) row.push_back(T.matrix()(r, c) * (c == 3 && r < 3 ? 1e3 : 1.0));
    rows.push_back(row);
  }
  return rows;
}

constexpr const char* kDetectHelp =
    "usage: platehand detect --source images:DIR|video:FILE|v4l2:/dev/videoN --camera CALIB.yaml [--dict NAME]\n"
    "                        [--marker-mm S] [--refinement R] [--json]\n"
    "  A text line per frame; with --json one JSON object per frame: frame (name or index), markers\n"
    "  [{id, corners, T_cam_marker (4x4, mm), reprojection_error_px, ambiguous}].\n"
    "  Defaults: --dict apriltag_36h11 (or OpenCV's DICT_ names; stag_hd11 ... stag_hd23 read STag), --marker-mm 40,\n"
    "  --refinement edge_fit\n"
    "  (none, subpixel, contour, apriltag, edge_fit).\n";
}  // namespace

int cmd_detect(const Argv& argv) {
  if (wants_help(argv, kDetectHelp)) return kExitOk;
  const Args args(argv, {"--json"}, {"--source", "--camera", "--dict", "--marker-mm", "--refinement"});
  const std::string source_spec = args.required_text("--source");
  // The arguments first (usage errors), then the files they name (input errors).
  marker::DetectorOptions options;
  options.dictionary = marker::canonical_dictionary_name(args.text("--dict", options.dictionary));
  if (!marker::is_known_dictionary(options.dictionary))
    throw UsageError("--dict: unknown marker dictionary '" + options.dictionary + "' (" + marker::dictionary_name_list() + ")");
  try {
    if (args.has("--refinement")) options.refinement = marker::parse_corner_refinement(args.text("--refinement", ""));
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  marker::CameraModel camera;
  try {
    camera = marker::load_camera_model(args.required_text("--camera"));
  } catch (const std::runtime_error& e) {
    throw InputError(std::string("--camera ") + e.what());
  }
  const double size = args.number("--marker-mm", 40.0, 1.0, 2000.0) * 1e-3;
  std::unique_ptr<drivers::opencv_camera::FrameSource> source;
  try {
    source = drivers::opencv_camera::make_frame_source(source_spec, camera.size.width, camera.size.height);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (source->configure() != hal::CallbackReturn::kSuccess) {
    const auto* folder = dynamic_cast<drivers::opencv_camera::ImageFolderCamera*>(source.get());
    const auto* video = dynamic_cast<drivers::opencv_camera::VideoCaptureCamera*>(source.get());
    throw InputError("--source " + args.text("--source", "") + ": " +
                     (folder ? folder->error() : video ? video->error() : "cannot open the source"));
  }
  source->set_intrinsics(camera.to_intrinsics());
  if (source->activate() != hal::CallbackReturn::kSuccess) throw InputError("--source " + args.text("--source", "") + ": the frame source did not start");
  const marker::MarkerDetector detector(options);
  std::map<int, double> sizes;
  for (int id = 0; id < marker::dictionary_size(options.dictionary); ++id) sizes[id] = size;  // every id at the given size
  long frames = 0, with_markers = 0;
  const bool is_live = source_spec.rfind("v4l2:", 0) == 0;
  for (;;) {
    hal::CameraFrame frame;
    const hal::ReturnType r = source->capture(frame, 1'000'000'000);
    if (r == hal::ReturnType::kDeactivate) break;
    if (r != hal::ReturnType::kOk) {
      if (is_live) continue;
      break;
    }
    if (source->last_image().size() != camera.size)
      std::fprintf(stderr, "platehand detect: warning: frame %s is %dx%d but the calibration is %dx%d\n",
                   source->last_name().c_str(), source->last_image().cols, source->last_image().rows, camera.size.width,
                   camera.size.height);
    const auto obs = detector.detect(source->last_image(), camera, sizes);
    nlohmann::json markers = nlohmann::json::array();
    for (const auto& o : obs) {
      nlohmann::json corners = nlohmann::json::array();
      for (const auto& c : o.corners) corners.push_back({c.x, c.y});
      nlohmann::json m = {{"id", o.id}, {"corners", corners}, {"ambiguous", o.ambiguous}};
      if (o.has_pose) {
        m["T_cam_marker"] = matrix_mm(o.T_cam_marker);
        m["reprojection_error_px"] = o.reprojection_error_px;
      }
      markers.push_back(m);
    }
    if (!obs.empty()) ++with_markers;
    const nlohmann::json line = {{"frame", source->last_name()}, {"index", frames}, {"markers", markers}};
    if (args.flag("--json")) {
      std::cout << line.dump() << std::endl;
    } else {
      std::printf("%s: %zu marker(s)", source->last_name().c_str(), obs.size());
      for (const auto& o : obs)
        if (o.has_pose)
          std::printf("  id %d at %.1f %.1f %.1f mm (reproj %.3f px%s)", o.id, o.T_cam_marker.translation().x() * 1e3,
                      o.T_cam_marker.translation().y() * 1e3, o.T_cam_marker.translation().z() * 1e3,
                      o.reprojection_error_px, o.ambiguous ? ", ambiguous" : "");
      std::printf("\n");
    }
    ++frames;
  }
  if (!args.flag("--json")) std::printf("%ld frames, %ld with markers\n", frames, with_markers);
  if (const auto* folder = dynamic_cast<const drivers::opencv_camera::ImageFolderCamera*>(source.get());
      folder && !folder->unreadable().empty()) {
    std::string names;
    for (std::size_t i = 0; i < folder->unreadable().size(); ++i) {
      if (i == 10) {
        names += ", ... (" + std::to_string(folder->unreadable().size()) + " in all)";
        break;
      }
      names += (i ? ", " : "") + folder->unreadable()[i];
    }
    if (frames == 0) throw InputError("--source " + args.text("--source", "") + ": no image could be read (unreadable: " + names + ")");
    std::fprintf(stderr, "platehand detect: warning: skipped unreadable images: %s\n", names.c_str());
  }
  if (frames > 0 && with_markers == 0)
    std::fprintf(stderr,
                 "platehand detect: no marker in any of the %ld frames: is the dictionary right? (--dict %s; the built-in "
                 "lab's instruments carry apriltag_36h11)\n",
                 frames, options.dictionary.c_str());
  return frames > 0 ? kExitOk : kExitFailure;
}

}  // namespace platehand::tools
