#pragma once
// The touch routine's and the contact detector's parameters: plain data, so that the
// configuration can hold them without depending on the controller's code (fsm/ uses
// them through fsm/touch_params.hpp).
#include "geometry/trajectory.hpp"

namespace platehand::config {

struct ContactDetectorParams {
  double approach_speed_mps = 0.010;
  double arm_fraction = 0.6;         // armed once v_along >= arm_fraction * approach speed
  double zero_band_fraction = 0.1;   // v_along <= this * approach speed counts as zero (hysteresis)
  int debounce_samples = 2;          // consecutive at-zero samples that confirm a crossing...
  double force_confirm_n = 1.0;      // ...or one at-zero sample with this much reaction force
  double force_backstop_n = 8.0;     // reaction force along -approach that declares contact anyway
  double max_travel_m = 0.020;       // beyond this from the start point: a miss
};

struct TouchParams {
  geometry::MotionLimits transfer_limits{0.15, 0.6, 6.0, 1.0, 4.0};
  double stiffness_npm = 800.0;
  double damping_nspm = 40.0;
  double force_limit_n = 15.0;       // impedance spring saturation
  double abort_force_n = 14.0;       // measured force that fails the touch (before contact is confirmed)
  double transfer_contact_force_n = 10.0;  // measured force that stops a transfer move (an unexpected contact)
  double settle_time_s = 0.03;
  double arrive_tolerance_m = 0.001;   // a position move is done when the arm is this close
  double phase_timeout_margin_s = 2.0;
  ContactDetectorParams detector;
};

}  // namespace platehand::config
