#pragma once
// The ChArUco board spec shared by `calibrate camera` and `sim render-board`.
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/aruco/charuco.hpp>

#include "geometry/marker/marker_detector.hpp"
#include "tools/cli/args.hpp"

namespace platehand::tools {

struct BoardSpec {
  int cols = 7, rows = 5;
  double square_m = 0.030, marker_m = 0.022;
  std::string dictionary = "apriltag_36h11";
};

inline BoardSpec parse_board(const std::string& text) {
  // charuco:COLSxROWS:SQUARE_MM:MARKER_MM:DICT
  BoardSpec b;
  std::vector<std::string> parts;
  std::stringstream in(text);
  for (std::string part; std::getline(in, part, ':');) parts.push_back(part);
  const std::string usage = "--board expects charuco:COLSxROWS:SQUARE_MM:MARKER_MM:DICT (e.g. charuco:7x5:30:22:apriltag_36h11), got '" + text + "'";
  if (parts.size() != 5 || parts[0] != "charuco") throw UsageError(usage);
  if (std::sscanf(parts[1].c_str(), "%dx%d", &b.cols, &b.rows) != 2 || b.cols < 3 || b.rows < 3 || b.cols > 50 || b.rows > 50)
    throw UsageError(usage + " (COLSxROWS: each 3..50)");
  char* end = nullptr;
  b.square_m = std::strtod(parts[2].c_str(), &end) * 1e-3;
  if (*end || !(b.square_m > 0)) throw UsageError(usage + " (SQUARE_MM must be positive)");
  b.marker_m = std::strtod(parts[3].c_str(), &end) * 1e-3;
  if (*end || !(b.marker_m > 0) || b.marker_m >= b.square_m) throw UsageError(usage + " (MARKER_MM must be positive and below SQUARE_MM)");
  b.dictionary = parts[4];
  int available = 0;
  try {
    available = geometry::marker::dictionary_by_name(b.dictionary)->bytesList.rows;
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const int needed = b.cols * b.rows / 2;  // a ChArUco board has a marker in every other square
  if (needed > available)
    throw UsageError("--board " + text + ": a " + std::to_string(b.cols) + "x" + std::to_string(b.rows) + " board needs " +
                     std::to_string(needed) + " markers but " + b.dictionary + " has " + std::to_string(available));
  return b;
}

inline cv::Ptr<cv::aruco::CharucoBoard> make_board(const BoardSpec& b) {
  return cv::aruco::CharucoBoard::create(b.cols, b.rows, static_cast<float>(b.square_m), static_cast<float>(b.marker_m),
                                         geometry::marker::dictionary_by_name(b.dictionary));
}

}  // namespace platehand::tools
