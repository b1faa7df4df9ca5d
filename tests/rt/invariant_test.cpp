#include "rt/invariant.hpp"

#include <gtest/gtest.h>

namespace platehand::rt {
namespace {

TEST(Invariant, AFailedDemandNamesItsFileLineAndCondition) {
  const int cycles = 3;
  EXPECT_NO_THROW(PLATEHAND_DEMAND(cycles == 3));
  try {
    PLATEHAND_DEMAND(cycles > 5);
    FAIL() << "no throw";
  } catch (const InvariantError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("invariant_test.cpp:"), std::string::npos) << what;
    EXPECT_NE(what.find("invariant failed: cycles > 5"), std::string::npos) << what;
  }
  try {
    PLATEHAND_DEMAND_WHY(cycles < 0, "cycles count up");
    FAIL() << "no throw";
  } catch (const std::logic_error& e) {
    EXPECT_NE(std::string(e.what()).find("cycles < 0 (cycles count up)"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace platehand::rt
