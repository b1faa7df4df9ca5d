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

TEST(Lifecycle, FailedHookLeavesStateUnchanged) {
  FailingActivate c;
  ASSERT_EQ(c.configure(), CallbackReturn::kSuccess);
  EXPECT_EQ(c.activate(), CallbackReturn::kError);
  EXPECT_EQ(c.lifecycle_state(), LifecycleState::kInactive);
}

}  // namespace
}  // namespace platehand::hal
