#pragma once
// Sub-pixel marker corners from the outer border edges: gradient-peak edge points along
// each side (in undistorted coordinates), a total-least-squares line per side, corners
// at the intersections (as the STag and AprilTag detectors do). Removes the few-tenths
// pixel bias of plain corner refinement. Pure algorithm; non-RT.
#include <array>
#include <vector>

#include <opencv2/core.hpp>

#include "geometry/marker/camera_model.hpp"

namespace platehand::geometry::marker {

struct EdgeRefineOptions {
  double search_px = 4.0;        // half-width of the search across each edge
  double corner_margin = 0.12;   // skip this fraction of each side next to the corners
  double smoothing_sigma_px = 0.8;
  int min_points_per_edge = 6;
  // A side whose edge points scatter about their line by more than this (RMS, pixels) is
  // not one straight edge: a neighbouring square's edge fell inside the search window, and
  // its line is not used. Image noise alone gives 0.1 to 0.35 px per point here.
  double max_line_rms_px = 0.6;
  // Cells across the marker (its bits plus the two border cells; 0: unknown). The search
  // then reaches at most 0.8 of a cell into the border: on a small marker (a ChArUco
  // board's) a wider window reaches the white data bits behind the thin black border,
  // which brightens the "dark" level and moves every edge point outward.
  int cells_per_side = 0;
  double max_search_cells = 0.8;
  double min_search_px = 1.5;
};

// What the edge fit did, corner by corner.
struct EdgeRefineResult {
  std::array<bool, 4> refined{};  // corner k moved to the intersection of its two fitted sides
  // Side k (corner k to k + 1): its edge points (undistorted normalised coordinates) when
  // its line fitted, else empty. A pose fit can use them directly.
  std::array<std::vector<cv::Point2d>, 4> side_points;
  int refined_count() const noexcept { return refined[0] + refined[1] + refined[2] + refined[3]; }
  bool all() const noexcept { return refined_count() == 4; }
};

// Each corner whose two sides both give a good line moves to their intersection; every
// other corner keeps its input position (a per-corner fall-back, so the fit is never worse
// than the corners it was given).
EdgeRefineResult refine_corners_by_edges(const cv::Mat& gray, const CameraModel& camera, std::array<cv::Point2d, 4>& corners,
                                         const EdgeRefineOptions& options = {});

}  // namespace platehand::geometry::marker
