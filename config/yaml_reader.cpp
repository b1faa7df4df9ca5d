#include "config/yaml_reader.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace platehand::config {

YamlReader::YamlReader(YAML::Node node, std::string file, std::string path)
    : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)) {}

namespace {
// yaml-cpp keeps both entries of a key given twice; the second would silently win or lose.
void reject_duplicate_keys(const YAML::Node& node, const std::string& label, const std::string& path) {
  if (node.IsMap()) {
    std::set<std::string> seen;
    for (const auto& kv : node) {
      const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : "?";
      const std::string here = path.empty() ? key : path + "." + key;
      if (!seen.insert(key).second) throw ConfigError(label, here, "given twice in the same map");
      reject_duplicate_keys(kv.second, label, here);
    }
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) reject_duplicate_keys(node[i], label, path + "[" + std::to_string(i) + "]");
  }
}

YAML::Node merged(const YAML::Node& base, const YAML::Node& over) {
  if (!base.IsMap() || !over.IsMap()) return YAML::Clone(over);
  YAML::Node out = YAML::Clone(base);
  for (const auto& kv : over) {
    const std::string key = kv.first.Scalar();
    out[key] = out[key].IsDefined() ? merged(out[key], kv.second) : YAML::Clone(kv.second);
  }
  return out;
}
}  // namespace

YamlReader YamlReader::from_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw ConfigError(path, "", "is a directory, not a YAML file");
  std::ifstream in(path);
  if (!in) throw ConfigError(path, "", "cannot open file (does it exist and is it readable?)");
  std::stringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw ConfigError(path, "", "cannot read the file");
  return from_text(buffer.str(), path);
}

YamlReader YamlReader::overlay(const YamlReader& defaults, const YamlReader& user) {
  return YamlReader(merged(defaults.node(), user.node()), user.file(), "");
}

YamlReader YamlReader::from_text(const std::string& text, const std::string& label) {
  try {
    YAML::Node root = YAML::Load(text);
    if (root.IsNull()) throw ConfigError(label, "", "the file is empty (a config names at least one key)");
    if (!root.IsMap()) throw ConfigError(label, "", "the document must be a YAML map of keys");
    reject_duplicate_keys(root, label, "");
    return YamlReader(root, label, "");
  } catch (const YAML::ParserException& e) {
    throw ConfigError(label, "", "YAML syntax error at line " + std::to_string(e.mark.line + 1) + ", column " +
                                     std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
}

void YamlReader::fail(const std::string& key, const std::string& reason) const {
  throw ConfigError(file_, key.empty() ? path_ : key_path(key), reason);
}

YAML::Node YamlReader::get(const std::string& key) const {
  if (!node_.IsMap()) fail("", "expected a map");
  const YAML::Node n = node_[key];
  if (!n.IsDefined() || n.IsNull()) fail(key, "missing required key");
  return n;
}

bool YamlReader::has(const std::string& key) const {
  if (!node_.IsMap()) return false;
  const YAML::Node n = node_[key];
  return n.IsDefined() && !n.IsNull();
}

YamlReader YamlReader::child(const std::string& key) const {
  const YAML::Node n = get(key);
  if (!n.IsMap()) fail(key, "expected a map of keys");
  return YamlReader(n, file_, key_path(key));
}

YamlReader YamlReader::child_or_empty(const std::string& key) const {
  if (!has(key)) return YamlReader(YAML::Node(YAML::NodeType::Map), file_, key_path(key));
  return child(key);
}

std::vector<YamlReader> YamlReader::sequence(const std::string& key) const {
  const YAML::Node n = get(key);
  if (!n.IsSequence()) fail(key, "expected a list");
  std::vector<YamlReader> out;
  for (std::size_t i = 0; i < n.size(); ++i) {
    if (!n[i].IsMap()) fail(key, "element " + std::to_string(i) + " must be a map of keys");
    out.emplace_back(n[i], file_, key_path(key) + "[" + std::to_string(i) + "]");
  }
  return out;
}

std::vector<YamlReader> YamlReader::sequence_or_empty(const std::string& key) const {
  return has(key) ? sequence(key) : std::vector<YamlReader>{};
}

std::vector<std::string> YamlReader::keys() const {
  std::vector<std::string> out;
  if (!node_.IsMap()) return out;
  for (const auto& kv : node_) out.push_back(kv.first.as<std::string>());
  return out;
}

double YamlReader::number(const std::string& key) const {
  const YAML::Node n = get(key);
  double v = 0.0;
  try {
    if (!n.IsScalar()) throw YAML::Exception(YAML::Mark::null_mark(), "");
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    fail(key, "expected a number, got '" + (n.IsScalar() ? n.Scalar() : std::string("a non-scalar")) + "'");
  }
  if (!std::isfinite(v)) fail(key, "must be finite");
  return v;
}

double YamlReader::number_or(const std::string& key, double fallback) const {
  return has(key) ? number(key) : fallback;
}

double YamlReader::positive(const std::string& key) const {
  const double v = number(key);
  if (!(v > 0.0)) fail(key, "must be positive, got " + node_[key].Scalar());
  return v;
}

double YamlReader::positive_or(const std::string& key, double fallback) const {
  return has(key) ? positive(key) : fallback;
}

double YamlReader::non_negative_or(const std::string& key, double fallback) const {
  if (!has(key)) return fallback;
  const double v = number(key);
  if (v < 0.0) fail(key, "must not be negative, got " + node_[key].Scalar());
  return v;
}

long YamlReader::integer_or(const std::string& key, long fallback) const {
  if (!has(key)) return fallback;
  const YAML::Node n = get(key);
  try {
    return n.as<long>();
  } catch (const YAML::Exception&) {
    fail(key, "expected an integer, got '" + (n.IsScalar() ? n.Scalar() : std::string("a non-scalar")) + "'");
  }
}

bool YamlReader::boolean_or(const std::string& key, bool fallback) const {
  if (!has(key)) return fallback;
  const YAML::Node n = get(key);
  try {
    return n.as<bool>();
  } catch (const YAML::Exception&) {
    fail(key, "expected true or false");
  }
}

std::string YamlReader::text(const std::string& key) const {
  const YAML::Node n = get(key);
  if (!n.IsScalar()) fail(key, "expected a string");
  return n.Scalar();
}

std::string YamlReader::text_or(const std::string& key, const std::string& fallback) const {
  return has(key) ? text(key) : fallback;
}

void YamlReader::only_keys(std::initializer_list<const char*> allowed) const {
  for (const std::string& k : keys()) {
    if (std::none_of(allowed.begin(), allowed.end(), [&](const char* a) { return k == a; })) {
      std::string list;
      for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      fail(k, "unknown key (allowed here: " + list + ")");
    }
  }
}

}  // namespace platehand::config
