#pragma once
// Contact by velocity zero-crossing (study section 2.4.3, Figure 4): during an impedance
// approach, contact is the moment the measured TCP velocity along the approach
// direction falls to zero after having reached approach speed. RT, allocation-free.
#include <cstdint>

#include <Eigen/Core>

#include "fsm/touch_params.hpp"
#include "hal/arm.hpp"

namespace platehand::fsm {

enum class DetectorEvent : std::uint8_t { kNone, kContact, kMiss };
enum class ContactVia : std::uint8_t { kNone, kZeroCrossing, kForceBackstop };
const char* to_string(ContactVia via) noexcept;

class ContactDetector {
 public:
  // RT. Begin watching an approach from `start_position` along unit `direction`.
  void start(const Eigen::Vector3d& start_position, const Eigen::Vector3d& direction,
             const ContactDetectorParams& params) noexcept;
  // RT. Feed one fresh sample and the wrench measured with it (base frame); returns
  // kContact or kMiss once, then keeps returning it.
  DetectorEvent update(const hal::ArmState& sample, const hal::Vector6d& wrench_base) noexcept;

  bool armed() const noexcept { return armed_; }
  DetectorEvent outcome() const noexcept { return outcome_; }
  ContactVia via() const noexcept { return via_; }
  const Eigen::Vector3d& contact_point() const noexcept { return contact_point_; }  // valid on kContact
  std::int64_t contact_stamp_ns() const noexcept { return contact_stamp_ns_; }
  double travel_m() const noexcept { return travel_m_; }
  double peak_speed_mps() const noexcept { return peak_speed_; }

 private:
  ContactDetectorParams params_;
  Eigen::Vector3d start_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction_ = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d previous_position_ = Eigen::Vector3d::Zero();
  double previous_speed_ = 0.0;
  std::int64_t previous_stamp_ns_ = 0;
  bool have_previous_ = false;
  bool armed_ = false;
  int at_zero_count_ = 0;
  Eigen::Vector3d candidate_point_ = Eigen::Vector3d::Zero();
  std::int64_t candidate_stamp_ns_ = 0;
  DetectorEvent outcome_ = DetectorEvent::kNone;
  ContactVia via_ = ContactVia::kNone;
  Eigen::Vector3d contact_point_ = Eigen::Vector3d::Zero();
  std::int64_t contact_stamp_ns_ = 0;
  double travel_m_ = 0.0;
  double peak_speed_ = 0.0;
};

}  // namespace platehand::fsm
