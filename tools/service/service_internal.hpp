#pragma once
// Helpers the service's own files share. Non-RT.
#include <chrono>
#include <string>

#include <nlohmann/json.hpp>

#include "tools/service/lab_service.hpp"

namespace platehand::app {

inline double unix_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// An API refusal: the HTTP status and {"error": {code, message[, field]}}.
inline ApiAnswer api_error(int status, const std::string& code, const std::string& message, const std::string& field = {}) {
  nlohmann::json e = {{"code", code}, {"message", message}};
  if (!field.empty()) e["field"] = field;
  return {status, {{"error", e}}};
}

// A Prometheus label value: backslash, quote and newline escaped.
inline std::string label_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '\\' || c == '"') out.push_back('\\');
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out.push_back(c);
  }
  return out;
}

}  // namespace platehand::app
