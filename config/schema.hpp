#pragma once
// The configuration schema: every key of robot.yaml and lab.yaml with its type, unit,
// bounds and meaning (config/default/schema.yaml, compiled in). The loaders check each
// value against it, CLI flags that set the same quantity take their bounds from it, and
// `platehand config schema` prints it with the built-in defaults. Non-RT.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "config/yaml_reader.hpp"

namespace platehand::config {

// What a key holds. Text ("number", ...) only in schema.yaml and the generated reference.
enum class SchemaType : std::uint8_t { kNumber, kInteger, kText, kBool, kChoice, kPose, kNumbers, kList, kMap };
const char* to_string(SchemaType type) noexcept;
bool parse_schema_type(const std::string& text, SchemaType& out) noexcept;

struct SchemaEntry {
  std::string key;      // dotted; `[]` any list element, `*` any map key
  SchemaType type = SchemaType::kText;
  std::string unit;
  std::string meaning;
  std::optional<double> min, max, above;  // inclusive, inclusive, exclusive lower
  int length = 0;                          // numbers: how many
  std::vector<std::string> choices;

  std::string bounds_text() const;  // "0.05..20", "> 0 and <= 100", "one of a, b", ""
  double lower_bound() const;       // min, or above (for a CLI flag), or -inf
  double upper_bound() const;       // max or +inf
  bool within(double value) const noexcept;
};

// document: "robot" or "lab". Throws std::logic_error for another name.
const std::vector<SchemaEntry>& schema(const std::string& document);
// Throws std::logic_error if the key is not in the schema (a programming error).
const SchemaEntry& schema_entry(const std::string& document, const std::string& key);
// The entry a concrete path (list indices as [i]) falls under, or nullptr.
const SchemaEntry* find_schema_entry(const std::string& document, const std::string& path);
// Every value in `root` (a whole document, after the overlay) that the schema describes
// has its type and bounds; ConfigError naming the file and the key otherwise.
void check_against_schema(const YamlReader& root, const std::string& document);
// The built-in default of an entry as flow YAML ("" when the built-in file leaves it out).
std::string schema_default_text(const std::string& document, const SchemaEntry& entry);
// docs/configuration.md's reference (GitHub markdown tables, both documents).
std::string schema_markdown(const std::vector<std::string>& documents = {"robot", "lab"});

const std::string& schema_yaml();  // the compiled-in schema file's text

}  // namespace platehand::config
