#pragma once
// Always-on invariant checks, in the spirit of Drake's DRAKE_DEMAND: one line per
// invariant. A failed one is a programming error, not bad input (input gets its own error
// naming the field). It throws rt::InvariantError naming the file, the line and the
// condition; inside a noexcept function (the RT path) that ends the process through
// std::terminate, which is what a broken invariant there must do.
#include <stdexcept>
#include <string>

namespace platehand::rt {

class InvariantError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

[[noreturn]] inline void invariant_failed(const char* condition, const char* file, int line, const char* why) {
  std::string text = std::string(file) + ":" + std::to_string(line) + ": invariant failed: " + condition;
  if (why != nullptr) text += std::string(" (") + why + ")";
  throw InvariantError(text);
}

}  // namespace platehand::rt

#define PLATEHAND_DEMAND(condition) \
  ((condition) ? static_cast<void>(0) : ::platehand::rt::invariant_failed(#condition, __FILE__, __LINE__, nullptr))
#define PLATEHAND_DEMAND_WHY(condition, why) \
  ((condition) ? static_cast<void>(0) : ::platehand::rt::invariant_failed(#condition, __FILE__, __LINE__, (why)))
