// platehand localize --contacts FILE [--json]: instrument pose from contacts measured
// elsewhere (hand-guiding, another robot, a log).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iostream>
#include <sstream>

#include <regex>

#include <nlohmann/json.hpp>

#include "geometry/touch_localization.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/commands.hpp"

namespace platehand::tools {

namespace {
constexpr const char* kHelp =
    "usage: platehand localize --contacts FILE [--json] [--study] [--outlier-mm T] [--max-tilt-deg D] [--enforce-level]\n"
    "  FILE (- reads stdin): {\"probe_radius_mm\": r, \"contacts\": [{\"face\": 1|2|3, \"center_mm\": [x,y,z],\n"
    "         \"approach\": [dx,dy,dz]}, ...]}   (sphere centres at contact; face 1 parallel to xy)\n"
    "  Output (mm, frame 'ref' = the contacts' frame): origin_mm (corner of the three true faces),\n"
    "  normals (outward, after orthogonalisation), T_ref_inst (4x4; z = face-1 normal,\n"
    "  x = face-2 normal, y = z x x), residuals_mm (per contact), outliers (contact indices),\n"
    "  retouch_faces. --study uses the study's exact 3-2-1 construction (first 3/2/1 per face).\n"
    "  Defaults: --outlier-mm 0.3, --max-tilt-deg 2 (Assumption II), face 1 not forced level.\n";

struct ContactsError {
  std::string code;
  std::string message;
};

[[noreturn]] void input_error(const std::string& code, const std::string& message) { throw ContactsError{code, message}; }

Eigen::Vector3d read_vec3(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3) input_error("malformed_json", where + " must be a list of 3 numbers");
  Eigen::Vector3d v;
  for (int k = 0; k < 3; ++k) {
    const auto& e = j[static_cast<std::size_t>(k)];
    if (e.is_null()) input_error("non_finite", where + "[" + std::to_string(k) + "] is null (NaN/Inf in the source?)");
    if (!e.is_number()) input_error("malformed_json", where + "[" + std::to_string(k) + "] is not a number");
    v(k) = e.get<double>();
    if (!std::isfinite(v(k))) input_error("non_finite", where + "[" + std::to_string(k) + "] is not finite");
  }
  return v;
}

geometry::ContactSet parse_contacts(const std::string& text) {
  nlohmann::json doc;
  try {
    // Accept the NaN/Infinity tokens some tools write, so they get the right error code.
    doc = nlohmann::json::parse(text, nullptr, true, true);
  } catch (const nlohmann::json::parse_error& e) {
    const bool has_nan = text.find("NaN") != std::string::npos || text.find("Infinity") != std::string::npos;
    // The position in our words, not the library's exception text.
    std::size_t line = 1, column = 1;
    for (std::size_t i = 0; i + 1 < e.byte && i < text.size(); ++i) {
      if (text[i] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    input_error(has_nan ? "non_finite" : "malformed_json",
                has_nan ? "the file contains NaN or Infinity"
                        : "not valid JSON: syntax error at line " + std::to_string(line) + ", column " + std::to_string(column));
  }
  if (!doc.is_object()) input_error("malformed_json", "the top level must be an object");
  // As strict as the YAML files: a misspelt key is an error, not silently nothing.
  for (const auto& [key, value] : doc.items())
    if (key != "probe_radius_mm" && key != "contacts")
      input_error("unknown_key", "unknown key '" + key + "' (allowed: probe_radius_mm, contacts)");
  geometry::ContactSet set;
  if (!doc.contains("probe_radius_mm")) input_error("malformed_json", "missing probe_radius_mm");
  const auto& r = doc["probe_radius_mm"];
  if (r.is_null()) input_error("non_finite", "probe_radius_mm is null");
  if (!r.is_number()) input_error("malformed_json", "probe_radius_mm must be a number");
  set.probe_radius_m = r.get<double>() * 1e-3;
  if (!std::isfinite(set.probe_radius_m)) input_error("non_finite", "probe_radius_mm is not finite");
  if (set.probe_radius_m < 0) input_error("bad_value", "probe_radius_mm must not be negative");
  if (!doc.contains("contacts") || !doc["contacts"].is_array()) input_error("malformed_json", "missing contacts list");
  const auto& list = doc["contacts"];
  if (list.size() > static_cast<std::size_t>(geometry::kMaxContacts))
    input_error("too_many_points", "at most " + std::to_string(geometry::kMaxContacts) + " contacts");
  for (std::size_t i = 0; i < list.size(); ++i) {
    const auto& c = list[i];
    const std::string where = "contacts[" + std::to_string(i) + "]";
    if (!c.is_object()) input_error("malformed_json", where + " must be an object");
    for (const auto& [key, value] : c.items())
      if (key != "face" && key != "center_mm" && key != "approach")
        input_error("unknown_key", where + ": unknown key '" + key + "' (allowed: face, center_mm, approach)");
    for (const char* key : {"face", "center_mm", "approach"})
      if (!c.contains(key)) input_error("malformed_json", where + " is missing '" + key + "'");
    if (!c["face"].is_number_integer()) input_error("bad_face_label", where + ".face must be 1, 2 or 3");
    geometry::FaceContact fc;
    fc.face = c["face"].get<int>();
    if (fc.face < 1 || fc.face > 3) input_error("bad_face_label", where + ".face must be 1, 2 or 3");
    fc.centre = read_vec3(c["center_mm"], where + ".center_mm") * 1e-3;
    fc.approach = read_vec3(c["approach"], where + ".approach");
    if (fc.approach.norm() < 1e-12) input_error("bad_value", where + ".approach must be non-zero");
    set.add(fc);
  }
  return set;
}

nlohmann::json vec_mm(const Eigen::Vector3d& v) { return {v.x() * 1e3, v.y() * 1e3, v.z() * 1e3}; }
nlohmann::json vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
}  // namespace

int cmd_localize(const Argv& argv) {
  if (wants_help(argv, kHelp)) return kExitOk;
  const Args args(argv, {"--json", "--study", "--enforce-level"}, {"--contacts", "--outlier-mm", "--max-tilt-deg"});
  const bool json = args.flag("--json");
  // Under --json, the general contract (README: Commands): code, exit_code, message, and for an error
  // in the contacts file its file and key (the JSON path the message begins with).
  auto report_error = [&](const std::string& code, const std::string& message, int exit_code, const std::string& file = {},
                          const std::string& detail = {}) {
    if (json) {
      nlohmann::json e = {{"code", code}, {"exit_code", exit_code}, {"message", message}};
      if (!file.empty()) e["file"] = file;
      if (!detail.empty()) {
        static const std::regex kKey(R"(^((probe_radius_mm|contacts)(\[\d+\])?(\.[a-z_]+)?(\[\d+\])?))");
        std::smatch m;
        if (std::regex_search(detail, m, kKey)) e["key"] = m[1].str();
        else if (std::regex_search(detail, m, std::regex("unknown key '([^']+)'"))) e["key"] = m[1].str();
      }
      std::cout << nlohmann::json{{"error", e}}.dump() << std::endl;
    } else {
      std::fprintf(stderr, "platehand localize: %s (%s)\n", message.c_str(), code.c_str());
    }
    return exit_code;
  };
  std::string path;
  geometry::LocalizationOptions options;
  try {
    path = args.required_text("--contacts");
    options.outlier_threshold_m = args.number("--outlier-mm", options.outlier_threshold_m * 1e3, 0.001, 1000) * 1e-3;
    options.max_tilt_rad = geometry::deg_to_rad(args.number("--max-tilt-deg", 2.0, 0.0, 90.0));
  } catch (const UsageError& e) {
    return report_error("usage", e.what(), kExitUsage);
  }
  options.enforce_level_face1 = args.flag("--enforce-level");
  std::stringstream buffer;
  if (path == "-") {  // the contacts on stdin
    buffer << std::cin.rdbuf();
  } else {
    std::ifstream in(path);
    if (!in || std::filesystem::is_directory(path)) return report_error("file_not_found", "cannot open '" + path + "'", kExitConfig);
    buffer << in.rdbuf();
  }
  geometry::ContactSet set;
  try {
    set = parse_contacts(buffer.str());
  } catch (const ContactsError& e) {
    return report_error(e.code, path + ": " + e.message, kExitConfig, path, e.message);
  }
  const geometry::LocalizationResult r =
      args.flag("--study") ? geometry::solve_six_point_study(set, options) : geometry::solve_touch_localization(set, options);
  if (!r.ok()) {
    std::string message = geometry::to_string(r.error);
    if (r.error_face) message += " (face " + std::to_string(r.error_face) + ")";
    if (r.error == geometry::LocalizationError::kPoorlyConstrained) {
      char why[96];
      std::snprintf(why, sizeof why, "; predicted corner error %.3f mm over the bound %.3f mm", r.predicted_corner_error_m * 1e3,
                    options.max_predicted_corner_error_m * 1e3);
      message += why;
    }
    return report_error(geometry::error_code(r.error), message, kExitConfig, path);
  }
  nlohmann::json residuals = nlohmann::json::array(), outliers = nlohmann::json::array(),
                 retouch = nlohmann::json::array();
  for (int i = 0; i < set.count; ++i) {
    residuals.push_back(r.residuals_m[static_cast<std::size_t>(i)] * 1e3);
    if (r.is_outlier[static_cast<std::size_t>(i)]) outliers.push_back(i);
  }
  for (int k = 0; k < 3; ++k)
    if (r.retouch_face[static_cast<std::size_t>(k)]) retouch.push_back(k + 1);
  nlohmann::json T = nlohmann::json::array();
  for (int row = 0; row < 4; ++row) {
    nlohmann::json line = nlohmann::json::array();
    for (int col = 0; col < 4; ++col)
      line.push_back(r.T_ref_inst.matrix()(row, col) * (col == 3 && row < 3 ? 1e3 : 1.0));
    T.push_back(line);
  }
  const nlohmann::json out = {
      {"origin_mm", vec_mm(r.T_ref_inst.translation())},
      {"normals", {{"1", vec(r.outward_normals[0])}, {"2", vec(r.outward_normals[1])}, {"3", vec(r.outward_normals[2])}}},
      {"T_ref_inst", T},
      {"residuals_mm", residuals},
      {"rms_residual_mm", r.rms_residual_m * 1e3},
      {"predicted_corner_error_mm", r.predicted_corner_error_m * 1e3},
      {"outliers", outliers},
      {"retouch_faces", retouch},
      {"tilt_deg", geometry::rad_to_deg(r.tilt_rad)},
      {"solver", args.flag("--study") ? "study_3_2_1" : "joint_least_squares"},
  };
  if (json) {
    std::cout << out.dump(2) << std::endl;
  } else {
    const Eigen::Vector3d o = r.T_ref_inst.translation() * 1e3;
    std::printf("instrument corner (mm): %.3f %.3f %.3f\n", o.x(), o.y(), o.z());
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d& n = r.outward_normals[static_cast<std::size_t>(k)];
      std::printf("face %d outward normal: %+.6f %+.6f %+.6f\n", k + 1, n.x(), n.y(), n.z());
    }
    std::printf("rms residual %.4f mm, tilt %.3f deg, %d outlier(s), predicted corner error %.4f mm\n",
                r.rms_residual_m * 1e3, geometry::rad_to_deg(r.tilt_rad), r.outlier_count, r.predicted_corner_error_m * 1e3);
    if (r.outlier_count) std::printf("touch again: %s\n", retouch.dump().c_str());
  }
  return kExitOk;
}

}  // namespace platehand::tools
