#include "config/schema.hpp"

#include <cmath>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

#include "config/lab_config.hpp"
#include "config/robot_config.hpp"

namespace platehand::config {

const char* to_string(SchemaType t) noexcept {
  switch (t) {
    case SchemaType::kNumber: return "number";
    case SchemaType::kInteger: return "integer";
    case SchemaType::kText: return "text";
    case SchemaType::kBool: return "bool";
    case SchemaType::kChoice: return "choice";
    case SchemaType::kPose: return "pose";
    case SchemaType::kNumbers: return "numbers";
    case SchemaType::kList: return "list";
    case SchemaType::kMap: return "map";
  }
  return "text";
}

bool parse_schema_type(const std::string& text, SchemaType& out) noexcept {
  for (const SchemaType t : {SchemaType::kNumber, SchemaType::kInteger, SchemaType::kText, SchemaType::kBool, SchemaType::kChoice,
                             SchemaType::kPose, SchemaType::kNumbers, SchemaType::kList, SchemaType::kMap})
    if (text == to_string(t)) {
      out = t;
      return true;
    }
  return false;
}

namespace {

std::string number_text(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

std::map<std::string, std::vector<SchemaEntry>> parse_schema() {
  const YAML::Node root = YAML::Load(schema_yaml());
  std::map<std::string, std::vector<SchemaEntry>> out;
  for (const char* document : {"robot", "lab"}) {
    for (const YAML::Node& n : root[document]) {
      SchemaEntry e;
      e.key = n["key"].as<std::string>();
      if (!parse_schema_type(n["type"].as<std::string>(), e.type))
        throw std::logic_error("schema.yaml: " + e.key + " has an unknown type '" + n["type"].as<std::string>() + "'");
      if (n["unit"]) e.unit = n["unit"].as<std::string>();
      if (n["meaning"]) e.meaning = n["meaning"].as<std::string>();
      if (n["min"]) e.min = n["min"].as<double>();
      if (n["max"]) e.max = n["max"].as<double>();
      if (n["above"]) e.above = n["above"].as<double>();
      if (n["length"]) e.length = n["length"].as<int>();
      if (n["choices"])
        for (const YAML::Node& c : n["choices"]) e.choices.push_back(c.as<std::string>());
      out[document].push_back(std::move(e));
    }
  }
  return out;
}

const std::map<std::string, std::vector<SchemaEntry>>& all() {
  static const auto parsed = parse_schema();
  return parsed;
}

std::vector<std::string> split(const std::string& key) {
  std::vector<std::string> parts;
  std::string part;
  for (char c : key) {
    if (c == '.') {
      parts.push_back(part);
      part.clear();
    } else if (c == '[') {
      parts.push_back(part);
      part = "[]";
      parts.push_back(part);
      part.clear();
    } else if (c == ']') {
      continue;
    } else {
      part.push_back(c);
    }
  }
  if (!part.empty()) parts.push_back(part);
  // "a[].b" splits to a, [], "", b: drop the empty segments the brackets leave.
  std::vector<std::string> out;
  for (auto& p : parts)
    if (!p.empty()) out.push_back(p);
  return out;
}

// A concrete path "instruments[2].touch" normalised to "instruments[].touch".
std::string normalised(const std::string& path) {
  std::string out;
  bool in_index = false;
  for (char c : path) {
    if (c == '[') {
      in_index = true;
      out += "[]";
    } else if (c == ']') {
      in_index = false;
    } else if (!in_index) {
      out.push_back(c);
    }
  }
  return out;
}

bool matches(const std::string& pattern, const std::string& path) {
  const auto a = split(pattern), b = split(normalised(path));
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i] != "*" && a[i] != b[i]) return false;
  return true;
}

[[noreturn]] void fail(const YamlReader& root, const std::string& path, const std::string& reason) {
  throw ConfigError(root.file(), path, reason);
}

double scalar_number(const YamlReader& root, const YAML::Node& n, const std::string& path) {
  if (!n.IsScalar()) fail(root, path, "expected a number");
  double v = 0.0;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    fail(root, path, "expected a number, got '" + n.Scalar() + "'");
  }
  if (!std::isfinite(v)) fail(root, path, "must be finite");
  return v;
}

void check_bounds(const YamlReader& root, const SchemaEntry& e, double v, const std::string& path) {
  if (!e.within(v))
    fail(root, path, "must be " + e.bounds_text() + (e.unit.empty() ? "" : " " + e.unit) + ", got " + number_text(v));
}

void check_value(const YamlReader& root, const SchemaEntry& e, const YAML::Node& n, const std::string& path) {
  if (e.type == SchemaType::kNumber) {
    check_bounds(root, e, scalar_number(root, n, path), path);
  } else if (e.type == SchemaType::kInteger) {
    const double v = scalar_number(root, n, path);
    if (std::floor(v) != v) fail(root, path, "must be a whole number, got " + n.Scalar());
    check_bounds(root, e, v, path);
  } else if (e.type == SchemaType::kBool) {
    bool b = false;
    if (!n.IsScalar() || !YAML::convert<bool>::decode(n, b)) fail(root, path, "expected true or false");
  } else if (e.type == SchemaType::kText || e.type == SchemaType::kChoice) {
    if (!n.IsScalar()) fail(root, path, "expected a text value");
    if (e.type == SchemaType::kChoice) {
      bool known = false;
      for (const auto& c : e.choices) known = known || c == n.Scalar();
      if (!known) fail(root, path, "must be " + e.bounds_text() + ", got '" + n.Scalar() + "'");
    }
  } else if (e.type == SchemaType::kNumbers) {
    if (!n.IsSequence() || static_cast<int>(n.size()) != e.length)
      fail(root, path, "expected a list of " + std::to_string(e.length) + " numbers");
    for (std::size_t i = 0; i < n.size(); ++i) {
      const std::string p = path + "[" + std::to_string(i) + "]";
      check_bounds(root, e, scalar_number(root, n[i], p), p);
    }
  } else if (e.type == SchemaType::kPose) {
    if (!n.IsMap()) fail(root, path, "expected {xyz_mm: [x, y, z], rpy_deg: [r, p, y]}");
    for (const char* part : {"xyz_mm", "rpy_deg"}) {
      const YAML::Node v = n[part];
      if (!v) continue;  // the parser names a missing xyz_mm
      const std::string p = path + "." + part;
      if (!v.IsSequence() || v.size() != 3) fail(root, p, "expected a list of 3 numbers");
      const double bound = std::string(part) == "xyz_mm" ? 1e7 : 720.0;
      for (std::size_t i = 0; i < 3; ++i) {
        const double x = scalar_number(root, v[i], p + "[" + std::to_string(i) + "]");
        if (std::abs(x) > bound)
          fail(root, p + "[" + std::to_string(i) + "]", "must be within -" + number_text(bound) + ".." + number_text(bound));
      }
    }
  }
  // list, map: their elements are checked by their own entries or by the driver.
}

void walk(const YamlReader& root, const std::string& document, const YAML::Node& n, const std::string& path) {
  if (!path.empty()) {
    if (const SchemaEntry* e = find_schema_entry(document, path)) {
      check_value(root, *e, n, path);
      return;
    }
  }
  if (n.IsMap()) {
    for (const auto& kv : n) {
      if (!kv.first.IsScalar()) continue;
      walk(root, document, kv.second, path.empty() ? kv.first.Scalar() : path + "." + kv.first.Scalar());
    }
  } else if (n.IsSequence()) {
    for (std::size_t i = 0; i < n.size(); ++i) walk(root, document, n[i], path + "[" + std::to_string(i) + "]");
  }
}

YAML::Node at(const YAML::Node& root, const std::vector<std::string>& parts) {
  YAML::Node n = YAML::Clone(root);
  for (const auto& p : parts) {
    if (p == "[]") {
      if (!n.IsSequence() || n.size() == 0) return YAML::Node();
      n = n[0];
    } else if (p == "*") {
      if (!n.IsMap() || n.size() == 0) return YAML::Node();
      n = n.begin()->second;
    } else {
      if (!n.IsMap() || !n[p]) return YAML::Node();
      n = n[p];
    }
  }
  return n;
}

std::string flow(const YAML::Node& n) {
  YAML::Emitter out;
  out.SetMapFormat(YAML::Flow);
  out.SetSeqFormat(YAML::Flow);
  out << n;
  return out.c_str();
}

std::string escape_cell(std::string s) {
  std::string out;
  for (char c : s) {
    if (c == '|') out += "\\|";
    else out.push_back(c);
  }
  return out;
}

}  // namespace

std::string SchemaEntry::bounds_text() const {
  if (!choices.empty()) {
    std::string s = "one of ";
    for (std::size_t i = 0; i < choices.size(); ++i) s += (i ? ", " : "") + choices[i];
    return s;
  }
  if (min && max) return number_text(*min) + ".." + number_text(*max);
  if (above && max) return "> " + number_text(*above) + " and <= " + number_text(*max);
  if (min) return ">= " + number_text(*min);
  if (above) return "> " + number_text(*above);
  if (max) return "<= " + number_text(*max);
  return "";
}

double SchemaEntry::lower_bound() const {
  if (min) return *min;
  if (above) return *above;
  return -std::numeric_limits<double>::infinity();
}

double SchemaEntry::upper_bound() const { return max ? *max : std::numeric_limits<double>::infinity(); }

bool SchemaEntry::within(double v) const noexcept {
  if (min && v < *min) return false;
  if (above && !(v > *above)) return false;
  if (max && v > *max) return false;
  return true;
}

const std::vector<SchemaEntry>& schema(const std::string& document) {
  const auto& m = all();
  const auto it = m.find(document);
  if (it == m.end()) throw std::logic_error("no schema for '" + document + "' (robot or lab)");
  return it->second;
}

const SchemaEntry* find_schema_entry(const std::string& document, const std::string& path) {
  for (const SchemaEntry& e : schema(document))
    if (matches(e.key, path)) return &e;
  return nullptr;
}

const SchemaEntry& schema_entry(const std::string& document, const std::string& key) {
  for (const SchemaEntry& e : schema(document))
    if (e.key == key) return e;
  throw std::logic_error("schema has no key '" + key + "' in " + document);
}

void check_against_schema(const YamlReader& root, const std::string& document) {
  walk(root, document, root.node(), "");
}

std::string schema_default_text(const std::string& document, const SchemaEntry& e) {
  const std::string& text = document == "robot" ? default_robot_yaml() : default_lab_yaml();
  const YAML::Node n = at(YAML::Load(text), split(e.key));
  if (!n.IsDefined() || n.IsNull()) return "";
  return flow(n);
}

std::string schema_markdown(const std::vector<std::string>& documents) {
  std::string out;
  for (const std::string& document : documents) {
    out += "#### " + document + ".yaml\n\n";
    out += "| key | type | unit | default | bounds | meaning |\n|---|---|---|---|---|---|\n";
    for (const SchemaEntry& e : schema(document)) {
      std::string def = schema_default_text(document, e);
      if (def.size() > 60) def = def.substr(0, 57) + "...";
      std::string type = e.type == SchemaType::kNumbers ? "numbers[" + std::to_string(e.length) + "]" : to_string(e.type);
      out += "| `" + e.key + "` | " + type + " | " + e.unit + " | " + (def.empty() ? "" : "`" + escape_cell(def) + "`") +
             " | " + escape_cell(e.bounds_text()) + " | " + escape_cell(e.meaning) + " |\n";
    }
    out += "\n";
  }
  return out;
}

}  // namespace platehand::config
