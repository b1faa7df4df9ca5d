#pragma once
// Typed, path-tracking access to a YAML tree. Every error names the file, the key path
// and the reason. Non-RT (throws ConfigError).
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

namespace platehand::config {

class ConfigError : public std::runtime_error {
 public:
  ConfigError(const std::string& file, const std::string& key, const std::string& reason)
      : std::runtime_error(file + ": " + (key.empty() ? std::string("(top level)") : key) + ": " + reason),
        file_(file), key_(key), reason_(reason) {}
  const std::string& file() const noexcept { return file_; }
  const std::string& key() const noexcept { return key_; }
  const std::string& reason() const noexcept { return reason_; }

 private:
  std::string file_, key_, reason_;
};

class YamlReader {
 public:
  YamlReader(YAML::Node node, std::string file, std::string path);

  // Parse a whole document; a syntax error names the file, line and column. A directory,
  // an empty document and a key given twice in one map are errors too.
  static YamlReader from_file(const std::string& path);
  static YamlReader from_text(const std::string& text, const std::string& label);
  // `user` laid over `defaults`: maps merge key by key, anything else (a value, a list)
  // replaces. So a user file changes exactly the keys it names. Errors name `user`'s file.
  static YamlReader overlay(const YamlReader& defaults, const YamlReader& user);

  bool has(const std::string& key) const;
  YamlReader child(const std::string& key) const;           // required map/sequence child
  YamlReader child_or_empty(const std::string& key) const;  // missing -> empty map
  std::vector<YamlReader> sequence(const std::string& key) const;  // required sequence
  std::vector<YamlReader> sequence_or_empty(const std::string& key) const;
  std::vector<std::string> keys() const;                    // of a map

  double number(const std::string& key) const;
  double number_or(const std::string& key, double fallback) const;
  double positive(const std::string& key) const;
  double positive_or(const std::string& key, double fallback) const;
  double non_negative_or(const std::string& key, double fallback) const;
  long integer_or(const std::string& key, long fallback) const;
  bool boolean_or(const std::string& key, bool fallback) const;
  std::string text(const std::string& key) const;
  std::string text_or(const std::string& key, const std::string& fallback) const;
  template <std::size_t N>
  std::array<double, N> numbers(const std::string& key) const;
  template <std::size_t N>
  std::array<double, N> numbers_or(const std::string& key, const std::array<double, N>& fallback) const {
    return has(key) ? numbers<N>(key) : fallback;
  }
  // Reject keys not in `allowed` (typos in config are errors, not silently ignored).
  void only_keys(std::initializer_list<const char*> allowed) const;

  [[noreturn]] void fail(const std::string& key, const std::string& reason) const;
  const std::string& file() const noexcept { return file_; }
  const std::string& path() const noexcept { return path_; }
  std::string key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  const YAML::Node& node() const noexcept { return node_; }

 private:
  YAML::Node get(const std::string& key) const;
  YAML::Node node_;
  std::string file_;
  std::string path_;
};

template <std::size_t N>
std::array<double, N> YamlReader::numbers(const std::string& key) const {
  const YAML::Node n = get(key);
  if (!n.IsSequence() || n.size() != N) fail(key, "expected a list of " + std::to_string(N) + " numbers");
  std::array<double, N> out{};
  for (std::size_t i = 0; i < N; ++i) {
    try {
      out[i] = n[i].as<double>();
    } catch (const YAML::Exception&) {
      fail(key, "element " + std::to_string(i) + " is not a number");
    }
    if (!std::isfinite(out[i])) fail(key, "element " + std::to_string(i) + " is not finite");
  }
  return out;
}

}  // namespace platehand::config
