#pragma once
// The marker dictionaries by name, without OpenCV: the config loader checks names with
// this, the OpenCV-linked detector maps the same names to its dictionaries.
#include <algorithm>
#include <cctype>
#include <iterator>
#include <string>

namespace platehand::geometry::marker {

inline constexpr const char* kDictionaryNames[] = {"apriltag_36h11", "apriltag_36h10", "apriltag_25h9",  "apriltag_16h5",
                                                   "aruco_4x4_50",   "aruco_5x5_100",  "aruco_6x6_250", "aruco_original"};

// Our short name for a dictionary; OpenCV's names (DICT_APRILTAG_36h11, DICT_4X4_50,
// DICT_ARUCO_ORIGINAL) name the same ones. Other text comes back unchanged.
inline std::string canonical_dictionary_name(const std::string& name) {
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

// "apriltag_36h11, apriltag_36h10, ...", for messages.
inline std::string dictionary_name_list() {
  std::string out;
  for (const char* d : kDictionaryNames) out += std::string(out.empty() ? "" : ", ") + d;
  return out;
}

}  // namespace platehand::geometry::marker
