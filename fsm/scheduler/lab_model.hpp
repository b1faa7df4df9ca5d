#pragma once
// The scheduler's view of a lab: sites with their capacity and run time, the robot's
// travel and action times, and a batch of plates, each with its own route through the
// sites. Non-RT and pure data; nothing here touches a device.
#include <string>
#include <vector>

#include "config/lab_config.hpp"

namespace platehand::fsm::scheduler {

using SiteIndex = int;
using PlateIndex = int;

enum class SiteKind { kStorage, kProcessor, kDiscard };

struct Site {
  std::string name;
  SiteKind kind = SiteKind::kProcessor;
  int capacity = 1;    // plates it holds at once (an instrument's site: 1; storage, discard: slots)
  double run_s = 0.0;  // a placed plate is ready to be picked this long after its place ends
};

// Whether the robot touches an instrument again on every visit (the study) or only when
// one marker look disagrees with the pose it remembers (lab.yaml `localize`).
using config::LocalizeMode;

// The robot's action times in seconds, per phase of the station executor; estimates that
// the executor's measured phase times replace (ActionTimeEstimator).
struct ActionTimes {
  double dock_s = 8.0;          // VL docking after the drive
  double marker_look_s = 3.7;   // camera step
  double touch_s = 27.6;        // 3-2-1 touch and pose solve
  double pick_s = 8.1;          // grasp and lift
  double place_s = 13.1;        // place and release
  double retract_s = 5.0;       // after either
  double drive_overhead_s = 8.2;  // each drive between two stations, beyond distance / speed
  double redock_drive_s = 4.8;    // the drive to the waypoint the base is at (every visit drives)
};

struct LabModel {
  std::vector<Site> sites;
  // travel_s[a][b]: driving from site a's station to site b's, its overhead included; the
  // diagonal is the drive to the waypoint the base is at. The robot starts at site
  // `start_site`'s station.
  std::vector<std::vector<double>> travel_s;
  SiteIndex start_site = 0;
  ActionTimes times;
  LocalizeMode localize = LocalizeMode::kOnChange;

  int site_count() const noexcept { return static_cast<int>(sites.size()); }
  // Arriving at a site's station: docking and localisation. `known`: the robot has a
  // pose for it from an earlier visit (with kOnChange, one look confirms it).
  bool touches(bool known) const noexcept { return localize == LocalizeMode::kEveryVisit || !known; }
  double visit_s(bool known) const noexcept {
    return times.dock_s + times.marker_look_s + (touches(known) ? times.touch_s : 0.0);
  }
  double pick_total_s() const noexcept { return times.pick_s + times.retract_s; }
  double place_total_s() const noexcept { return times.place_s + times.retract_s; }
  SiteIndex site(const std::string& name) const;       // std::invalid_argument naming it
  SiteIndex find_site(const std::string& name) const noexcept;  // -1 if none
};

struct PlateSpec {
  std::string id;                // its barcode
  std::vector<SiteIndex> route;  // route[0]: where it starts; route.back(): where it ends
};

struct Batch {
  std::vector<PlateSpec> plates;
  int plate_count() const noexcept { return static_cast<int>(plates.size()); }
};

// Throws std::invalid_argument naming the plate, site or field: an empty or one-site
// route, a site index out of range, a route that stays at one site, duplicate plate ids,
// more plates starting or ending at a site than it has slots, a negative time, a travel
// table of the wrong shape.
void validate(const LabModel& lab, const Batch& batch);

}  // namespace platehand::fsm::scheduler
