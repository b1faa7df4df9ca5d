// platehand config print|check|schema: the effective configuration, its validation
// without running anything, and the schema every key is checked against.
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "config/schema.hpp"
#include "tools/bringup/device_table.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/commands.hpp"

namespace platehand::tools {
namespace {

const char* kHelp =
    "usage: platehand config print robot|lab [--config FILE] [--lab FILE]\n"
    "       platehand config check [--config FILE] [--lab FILE] [--json]\n"
    "       platehand config schema [robot|lab] [--markdown | --json]\n"
    "  print   the effective file: the built-in default with FILE laid over it (maps merge,\n"
    "          values and lists replace), after validation. Default: the built-in file.\n"
    "  check   load and validate both files as run would (types, bounds, drivers and their\n"
    "          params, the sim: block, the calibration files, the plate's path through the\n"
    "          protocol) without starting anything. Exit 0 valid, 3 not (naming file and key).\n"
    "  schema  every key with type, unit, built-in default, bounds and meaning; --markdown\n"
    "          is docs/configuration.md's reference, --json for scripts. Default: both.\n";

config::YamlReader merged(const std::string& document, const std::string& path) {
  const std::string& text = document == "robot" ? config::default_robot_yaml() : config::default_lab_yaml();
  const config::YamlReader defaults = config::YamlReader::from_text(text, "<built-in " + document + ".yaml>");
  return path.empty() ? defaults : config::YamlReader::overlay(defaults, config::YamlReader::from_file(path));
}

int print(const Argv& argv) {
  if (argv.empty() || (argv[0] != "robot" && argv[0] != "lab"))
    throw UsageError("config print needs robot or lab; " + std::string(kHelp));
  const Args args(Argv(argv.begin() + 1, argv.end()), {}, {"--config", "--lab"});
  const bool robot = argv[0] == "robot";
  const std::string path = args.text(robot ? "--config" : "--lab", "");
  // Validate first: print shows only a configuration that would load.
  if (robot) (void)bringup::load_robot_config_checked(path);
  else (void)(path.empty() ? config::default_lab_config() : config::load_lab_config(path));
  YAML::Emitter out;
  out << merged(argv[0], path).node();
  std::printf("# effective %s configuration: %s\n%s\n", argv[0].c_str(),
              path.empty() ? "the built-in file" : ("the built-in file with " + path + " laid over it").c_str(), out.c_str());
  return kExitOk;
}

int check(const Argv& argv) {
  const Args args(argv, {"--json"}, {"--config", "--lab"});
  const std::string robot_path = args.text("--config", ""), lab_path = args.text("--lab", "");
  const config::RobotConfig robot = bringup::load_robot_config_checked(robot_path);
  const config::LabConfig lab = lab_path.empty() ? config::default_lab_config() : config::load_lab_config(lab_path);
  check_protocol_custody(lab);
  if (args.flag("--json")) {
    std::printf("%s\n", nlohmann::json{{"valid", true},
                                       {"robot", robot_path.empty() ? "<built-in>" : robot_path},
                                       {"lab", lab_path.empty() ? "<built-in>" : lab_path},
                                       {"instruments", lab.instruments.size()},
                                       {"stations", lab.stations.size()},
                                       {"protocol_steps", lab.protocol.size()}}
                            .dump(2)
                            .c_str());
  } else {
    std::printf("valid: robot %s, lab %s (%zu instruments, %zu stations, %zu protocol steps)\n",
                robot_path.empty() ? "<built-in>" : robot_path.c_str(), lab_path.empty() ? "<built-in>" : lab_path.c_str(),
                lab.instruments.size(), lab.stations.size(), lab.protocol.size());
  }
  return kExitOk;
}

int schema(const Argv& argv) {
  std::vector<std::string> documents;
  Argv flags;
  for (const auto& a : argv) {
    if (a == "robot" || a == "lab") documents.push_back(a);
    else if (a.rfind("--", 0) != 0) throw UsageError("config schema takes robot or lab, got '" + a + "'");
    else flags.push_back(a);
  }
  const Args args(flags, {"--markdown", "--json"}, {});
  if (documents.empty()) documents = {"robot", "lab"};
  if (args.flag("--markdown") && args.flag("--json")) throw UsageError("--markdown and --json exclude each other");
  if (args.flag("--markdown")) {
    std::fputs(config::schema_markdown(documents).c_str(), stdout);  // both: docs/configuration.md's reference
    return kExitOk;
  }
  if (args.flag("--json")) {
    nlohmann::json out = nlohmann::json::object();
    for (const auto& d : documents) {
      nlohmann::json list = nlohmann::json::array();
      for (const config::SchemaEntry& e : config::schema(d)) {
        nlohmann::json j = {{"key", e.key}, {"type", config::to_string(e.type)}, {"meaning", e.meaning}};
        if (!e.unit.empty()) j["unit"] = e.unit;
        if (e.min) j["min"] = *e.min;
        if (e.max) j["max"] = *e.max;
        if (e.above) j["above"] = *e.above;
        if (e.length) j["length"] = e.length;
        if (!e.choices.empty()) j["choices"] = e.choices;
        const std::string def = config::schema_default_text(d, e);
        if (!def.empty()) j["default"] = def;
        list.push_back(j);
      }
      out[d] = list;
    }
    std::printf("%s\n", out.dump(2).c_str());
    return kExitOk;
  }
  for (const auto& d : documents) {
    std::printf("%s.yaml\n", d.c_str());
    for (const config::SchemaEntry& e : config::schema(d)) {
      const std::string def = config::schema_default_text(d, e);
      const std::string bounds = e.bounds_text();
      std::printf("  %s  (%s%s%s)%s%s\n      %s\n", e.key.c_str(),
                  e.type == config::SchemaType::kNumbers ? ("numbers[" + std::to_string(e.length) + "]").c_str() : config::to_string(e.type),
                  e.unit.empty() ? "" : ", ", e.unit.c_str(), def.empty() ? "" : ("  default " + def).c_str(),
                  bounds.empty() ? "" : ("  " + bounds).c_str(), e.meaning.c_str());
    }
  }
  return kExitOk;
}

}  // namespace

int cmd_config(const Argv& argv) {
  if (argv.empty()) throw UsageError(std::string("config needs print, check or schema\n") + kHelp);
  if (argv[0] == "--help" || argv[0] == "-h") {
    std::fputs(kHelp, stdout);
    return kExitOk;
  }
  const Argv rest(argv.begin() + 1, argv.end());
  if (wants_help(rest, kHelp)) return kExitOk;
  if (argv[0] == "print") return print(rest);
  if (argv[0] == "check") return check(rest);
  if (argv[0] == "schema") return schema(rest);
  throw UsageError("unknown config command '" + argv[0] + "' (print, check or schema)");
}

}  // namespace platehand::tools
