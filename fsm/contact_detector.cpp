#include "fsm/contact_detector.hpp"

#include <algorithm>

namespace platehand::fsm {

const char* to_string(ContactVia via) noexcept {
  switch (via) {
    case ContactVia::kNone: return "none";
    case ContactVia::kZeroCrossing: return "zero_crossing";
    case ContactVia::kForceBackstop: return "force_backstop";
  }
  return "?";
}

void ContactDetector::start(const Eigen::Vector3d& start_position, const Eigen::Vector3d& direction,
                            const ContactDetectorParams& params) noexcept {
  *this = ContactDetector();
  params_ = params;
  start_ = start_position;
  direction_ = direction.normalized();
}

DetectorEvent ContactDetector::update(const hal::ArmState& sample, const hal::Vector6d& wrench_base) noexcept {
  if (outcome_ != DetectorEvent::kNone) return outcome_;
  const Eigen::Vector3d p = sample.T_base_tcp.translation();
  const double v_along = sample.tcp_twist.head<3>().dot(direction_);
  const double reaction_n = -wrench_base.head<3>().dot(direction_);
  travel_m_ = (p - start_).dot(direction_);
  peak_speed_ = std::max(peak_speed_, v_along);

  if (reaction_n > params_.force_backstop_n) {
    outcome_ = DetectorEvent::kContact;
    via_ = ContactVia::kForceBackstop;
    contact_point_ = at_zero_count_ > 0 ? candidate_point_ : p;
    contact_stamp_ns_ = at_zero_count_ > 0 ? candidate_stamp_ns_ : sample.header.stamp_ns;
    return outcome_;
  }
  if (!armed_ && v_along >= params_.arm_fraction * params_.approach_speed_mps) armed_ = true;

  const double zero_band = params_.zero_band_fraction * params_.approach_speed_mps;
  if (armed_ && v_along <= zero_band) {
    if (at_zero_count_ == 0) {
      // Interpolate the crossing of v_along = 0 between the previous and this sample.
      candidate_point_ = p;
      candidate_stamp_ns_ = sample.header.stamp_ns;
      if (have_previous_ && previous_speed_ > 0.0 && v_along < 0.0) {
        const double alpha = previous_speed_ / (previous_speed_ - v_along);
        candidate_point_ = previous_position_ + alpha * (p - previous_position_);
        candidate_stamp_ns_ = previous_stamp_ns_ +
            static_cast<std::int64_t>(alpha * static_cast<double>(sample.header.stamp_ns - previous_stamp_ns_));
      }
    }
    if (++at_zero_count_ >= params_.debounce_samples || reaction_n >= params_.force_confirm_n) {
      outcome_ = DetectorEvent::kContact;
      via_ = ContactVia::kZeroCrossing;
      contact_point_ = candidate_point_;
      contact_stamp_ns_ = candidate_stamp_ns_;
      return outcome_;
    }
  } else {
    at_zero_count_ = 0;
  }
  if (travel_m_ > params_.max_travel_m) {
    outcome_ = DetectorEvent::kMiss;
    return outcome_;
  }
  previous_position_ = p;
  previous_speed_ = v_along;
  previous_stamp_ns_ = sample.header.stamp_ns;
  have_previous_ = true;
  return outcome_;
}

}  // namespace platehand::fsm
