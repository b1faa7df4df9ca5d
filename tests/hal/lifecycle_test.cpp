#include "hal/lifecycle.hpp"

#include <gtest/gtest.h>

namespace platehand::hal {
namespace {

class FailingActivate : public LifecycleComponent {
 protected:
  CallbackReturn on_activate() override { return CallbackReturn::kError; }
};

TEST(Lifecycle, FollowsRos2ControlOrder) {
  LifecycleComponent c;
  EXPECT_EQ(c.lifecycle_state(), LifecycleState::kUnconfigured);
  EXPECT_EQ(c.activate(), CallbackReturn::kFailure);  // must configure first
  EXPECT_EQ(c.configure(), CallbackReturn::kSuccess);
  EXPECT_EQ(c.lifecycle_state(), LifecycleState::kInactive);
  EXPECT_EQ(c.activate(), CallbackReturn::kSuccess);
  EXPECT_TRUE(c.is_active());
  EXPECT_EQ(c.configure(), CallbackReturn::kFailure);
  EXPECT_EQ(c.deactivate(), CallbackReturn::kSuccess);
  EXPECT_EQ(c.cleanup(), CallbackReturn::kSuccess);
  EXPECT_EQ(c.lifecycle_state(), LifecycleState::kUnconfigured);
}

class FailingConfigure : public LifecycleComponent {
 protected:
  CallbackReturn on_configure() override { return CallbackReturn::kFailure; }
};
class UnrecoverableError : public LifecycleComponent {
 public:
  int errors = 0;
 protected:
  CallbackReturn on_activate() override { return CallbackReturn::kError; }
  CallbackReturn on_error() override {
    ++errors;
    return CallbackReturn::kError;
  }
};

TEST(Lifecycle, FailedHookLeavesStateUnchanged) {
  FailingConfigure c;
  EXPECT_EQ(c.configure(), CallbackReturn::kFailure);
  EXPECT_EQ(c.lifecycle_state(), LifecycleState::kUnconfigured);
}

TEST(Lifecycle, ErrorInAHookRunsOnErrorAndLandsUnconfigured) {
  FailingActivate c;
  ASSERT_EQ(c.configure(), CallbackReturn::kSuccess);
  EXPECT_EQ(c.activate(), CallbackReturn::kError);
  EXPECT_EQ(c.lifecycle_state(), LifecycleState::kUnconfigured);  // on_error succeeded: configure may be tried again
  EXPECT_EQ(c.configure(), CallbackReturn::kSuccess);
}

TEST(Lifecycle, FailedErrorHandlingFinalizes) {
  UnrecoverableError c;
  ASSERT_EQ(c.configure(), CallbackReturn::kSuccess);
  EXPECT_EQ(c.activate(), CallbackReturn::kError);
  EXPECT_EQ(c.errors, 1);
  EXPECT_EQ(c.lifecycle_state(), LifecycleState::kFinalized);
  EXPECT_EQ(c.configure(), CallbackReturn::kFailure);
}

TEST(Lifecycle, ShutdownFinalizesFromAnyState) {
  LifecycleComponent a, b;
  EXPECT_EQ(a.shutdown(), CallbackReturn::kSuccess);
  EXPECT_EQ(a.lifecycle_state(), LifecycleState::kFinalized);
  EXPECT_EQ(a.shutdown(), CallbackReturn::kFailure);
  ASSERT_EQ(b.configure(), CallbackReturn::kSuccess);
  ASSERT_EQ(b.activate(), CallbackReturn::kSuccess);
  EXPECT_EQ(b.shutdown(), CallbackReturn::kSuccess);
  EXPECT_EQ(b.lifecycle_state(), LifecycleState::kFinalized);
}

}  // namespace
}  // namespace platehand::hal
