#pragma once
// The marker dictionaries by name, without OpenCV: the config loader checks names with
// this, the OpenCV-linked detector maps the same names to its dictionaries.
#include <algorithm>
#include <cctype>
#include <cstddef>
#include <iterator>
#include <string>

namespace platehand::geometry::marker {

// OpenCV's ArUco and AprilTag dictionaries, then the STag libraries (geometry/marker/stag.hpp).
inline constexpr const char* kDictionaryNames[] = {
    "apriltag_36h11", "apriltag_36h10", "apriltag_25h9", "apriltag_16h5", "aruco_4x4_50", "aruco_5x5_100",
    "aruco_6x6_250",  "aruco_original", "stag_hd11",     "stag_hd13",     "stag_hd15",    "stag_hd17",
    "stag_hd19",      "stag_hd21",      "stag_hd23"};
inline constexpr std::size_t kArucoDictionaryCount = 8;  // the first ones: OpenCV's

// Our short name for a dictionary; OpenCV's names (DICT_APRILTAG_36h11, DICT_4X4_50,
// DICT_ARUCO_ORIGINAL) name the same ones, and STag's are taken in any case (STAG_HD21).
// Other text comes back unchanged.
inline std::string canonical_dictionary_name(const std::string& name) {
  if (name.size() == 9 && (name.rfind("STAG_HD", 0) == 0 || name.rfind("Stag_HD", 0) == 0 || name.rfind("stag_HD", 0) == 0)) {
    std::string s = name;
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
  }
  if (name.rfind("DICT_", 0) != 0) return name;
  std::string s = name.substr(5);
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (s.rfind("apriltag_", 0) == 0 || s == "aruco_original") return s;
  return "aruco_" + s;
}

inline bool is_known_dictionary(const std::string& name) {
  const std::string n = canonical_dictionary_name(name);
  return std::any_of(std::begin(kDictionaryNames), std::end(kDictionaryNames), [&](const char* d) { return n == d; });
}

// How many markers a dictionary holds (ids 0 to size - 1); 0 for an unknown name.
inline int dictionary_size(const std::string& name) {
  static constexpr int kSizes[] = {587, 2320, 35, 30, 50, 100, 250, 1024, 22309, 2884, 766, 157, 38, 12, 6};
  static_assert(std::size(kSizes) == std::size(kDictionaryNames));
  const std::string n = canonical_dictionary_name(name);
  for (std::size_t i = 0; i < std::size(kDictionaryNames); ++i)
    if (n == kDictionaryNames[i]) return kSizes[i];
  return 0;
}

// "apriltag_36h11, apriltag_36h10, ...", for messages.
inline std::string dictionary_name_list() {
  std::string out;
  for (const char* d : kDictionaryNames) out += std::string(out.empty() ? "" : ", ") + d;
  return out;
}

}  // namespace platehand::geometry::marker
