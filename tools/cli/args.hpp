#pragma once
// Minimal `--flag value` parser for the subcommands. Unknown flags, missing values and
// malformed numbers are UsageError naming the argument. Non-RT.
#include <cstdint>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace platehand::tools {

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// An input file or device named by an argument is missing or unreadable (exit 3, like a
// bad config file); the message names the argument.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A comma-separated list of counts, each 1 .. max ("1,4,8"); UsageError naming `option`.
std::vector<int> parse_count_list(const std::string& option, const std::string& text, int max);

// ADDR:PORT for an HTTP listener (serve, fleet); UsageError naming `option` unless the
// port is a whole number 1 .. 65535.
struct ListenAddress {
  std::string host;
  int port = 0;
};
ListenAddress parse_listen_address(const std::string& option, const std::string& text);

// True (after printing `help` to stdout) when --help or -h is among the arguments.
bool wants_help(const std::vector<std::string>& argv, const char* help);

class Args {
 public:
  // `flags` take no value (e.g. --json); `options` take one.
  Args(const std::vector<std::string>& argv, std::set<std::string> flags, std::set<std::string> options);

  bool flag(const std::string& name) const { return flags_set_.count(name) != 0; }
  bool has(const std::string& name) const { return values_.count(name) != 0; }
  std::string text(const std::string& name, const std::string& fallback) const;
  std::string required_text(const std::string& name) const;
  long integer(const std::string& name, long fallback, long min, long max) const;
  double number(const std::string& name, double fallback, double min, double max) const;
  std::uint64_t seed(const std::string& name, std::uint64_t fallback) const;

 private:
  std::set<std::string> flags_set_;
  std::map<std::string, std::string> values_;
};

}  // namespace platehand::tools
