#include "tools/cli/args.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace platehand::tools {

bool wants_help(const std::vector<std::string>& argv, const char* help) {
  for (const auto& a : argv)
    if (a == "--help" || a == "-h") {
      std::fputs(help, stdout);
      return true;
    }
  return false;
}

Args::Args(const std::vector<std::string>& argv, std::set<std::string> flags, std::set<std::string> options) {
  for (std::size_t i = 0; i < argv.size(); ++i) {
    std::string a = argv[i];
    std::string inline_value;
    bool has_inline = false;
    if (const auto eq = a.find('='); a.rfind("--", 0) == 0 && eq != std::string::npos) {
      inline_value = a.substr(eq + 1);
      a = a.substr(0, eq);
      has_inline = true;
    }
    if (flags.count(a)) {
      if (has_inline) throw UsageError(a + " takes no value");
      flags_set_.insert(a);
    } else if (options.count(a)) {
      if (has_inline) {
        values_[a] = inline_value;
      } else {
        if (i + 1 >= argv.size()) throw UsageError(a + " needs a value");
        values_[a] = argv[++i];
      }
    } else {
      std::string known;
      for (const auto& f : flags) known += " " + f;
      for (const auto& o : options) known += " " + o + " V";
      throw UsageError("unknown argument '" + argv[i] + "' (accepted:" + known + ")");
    }
  }
}

std::string Args::text(const std::string& name, const std::string& fallback) const {
  const auto it = values_.find(name);
  return it == values_.end() ? fallback : it->second;
}

std::string Args::required_text(const std::string& name) const {
  const auto it = values_.find(name);
  if (it == values_.end()) throw UsageError(name + " is required");
  return it->second;
}

long Args::integer(const std::string& name, long fallback, long min, long max) const {
  const auto it = values_.find(name);
  if (it == values_.end()) return fallback;
  errno = 0;
  char* end = nullptr;
  const long v = std::strtol(it->second.c_str(), &end, 10);
  if (it->second.empty() || *end != '\0' || errno != 0)
    throw UsageError(name + " expects an integer, got '" + it->second + "'");
  if (v < min || v > max)
    throw UsageError(name + " must be in " + std::to_string(min) + ".." + std::to_string(max) + ", got " + it->second);
  return v;
}

double Args::number(const std::string& name, double fallback, double min, double max) const {
  const auto it = values_.find(name);
  if (it == values_.end()) return fallback;
  char* end = nullptr;
  const double v = std::strtod(it->second.c_str(), &end);
  if (it->second.empty() || *end != '\0' || !std::isfinite(v))
    throw UsageError(name + " expects a finite number, got '" + it->second + "'");
  if (v < min || v > max) {
    auto g = [](double x) {
      char b[32];
      std::snprintf(b, sizeof b, "%g", x);
      return std::string(b);
    };
    throw UsageError(name + " must be in " + g(min) + ".." + g(max) + ", got " + it->second);
  }
  return v;
}

std::uint64_t Args::seed(const std::string& name, std::uint64_t fallback) const {
  const auto it = values_.find(name);
  if (it == values_.end()) return fallback;
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(it->second.c_str(), &end, 10);
  if (it->second.empty() || it->second[0] == '-' || *end != '\0' || errno != 0)
    throw UsageError(name + " expects a non-negative integer, got '" + it->second + "'");
  return v;
}

ListenAddress parse_listen_address(const std::string& option, const std::string& text) {
  const auto colon = text.rfind(':');
  char* end = nullptr;
  const long port = colon == std::string::npos ? 0 : std::strtol(text.c_str() + colon + 1, &end, 10);
  if (colon == std::string::npos || colon == 0 || end == text.c_str() + colon + 1 || *end != '\0' || port < 1 || port > 65535)
    throw UsageError(option + " must be ADDR:PORT with a port 1..65535, got '" + text + "'");
  return {text.substr(0, colon), static_cast<int>(port)};
}

std::vector<int> parse_count_list(const std::string& option, const std::string& text, int max) {
  std::vector<int> out;
  std::size_t begin = 0;
  while (begin <= text.size()) {
    const std::size_t end = std::min(text.find(',', begin), text.size());
    const std::string item = text.substr(begin, end - begin);
    std::size_t used = 0;
    long n = 0;
    try {
      n = std::stol(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || item.empty() || n < 1 || n > max)
      throw UsageError(option + ": '" + item + "' is not a count from 1 to " + std::to_string(max) + " (a list such as 1,4,8)");
    out.push_back(static_cast<int>(n));
    begin = end + 1;
  }
  return out;
}

}  // namespace platehand::tools
