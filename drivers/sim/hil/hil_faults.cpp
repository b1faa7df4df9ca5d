#include "drivers/sim/hil/hil_faults.hpp"

#include <set>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "config/yaml_reader.hpp"

namespace platehand::drivers::sim {

std::vector<HilFault> load_hil_faults(const std::string& path, const config::LabConfig& lab) {
  const config::YamlReader root = config::YamlReader::from_file(path);
  root.only_keys({"faults"});
  std::vector<HilFault> out;
  for (const config::YamlReader& f : root.sequence("faults")) {
    HilFault x;
    f.only_keys({"at_s", "on", "nth", "after_s", "egm_drop", "ft_stop", "can_bus_off", "gripper_timeout", "camera_freeze",
                 "instrument_moved", "mir_abort"});
    if (f.has("at_s") == f.has("on")) f.fail("at_s", "give exactly one trigger: at_s (seconds) or on (INSTRUMENT.CALL)");
    if (f.has("at_s")) {
      x.at_s = f.number("at_s");
      if (!(x.at_s >= 0.0) || x.at_s > 86400.0) f.fail("at_s", "must be 0..86400 s");
      if (f.has("nth")) f.fail("nth", "goes with on, not at_s");
      if (f.has("after_s")) f.fail("after_s", "goes with on, not at_s (add the delay to at_s)");
    } else {
      const std::string on = f.text("on");
      const auto dot = on.find('.');
      if (dot == std::string::npos) f.fail("on", "must be INSTRUMENT.CALL, e.g. plate_sealer.prepare_for_input or plate_sealer.docked");
      x.on_instrument = on.substr(0, dot);
      x.on_call = on.substr(dot + 1);
      if (!lab.has_instrument(x.on_instrument)) f.fail("on", "the lab has no instrument '" + x.on_instrument + "'");
      static const char* kCalls[] = {"prepare_for_input", "labware_delivered", "start_run", "prepare_for_output",
                                     "labware_removed", "report_fault", "docked"};
      bool known = false;
      for (const char* c : kCalls) known = known || x.on_call == c;
      if (!known)
        f.fail("on", "unknown call '" + x.on_call +
                         "' (prepare_for_input, labware_delivered, start_run, prepare_for_output, labware_removed, "
                         "report_fault, or docked: the MiR docked at the instrument's station)");
      if (x.on_call == "docked") {
        bool has_station = false;
        for (const auto& s : lab.stations) has_station = has_station || s.instrument == x.on_instrument;
        if (!has_station) f.fail("on", "no station of the lab serves instrument '" + x.on_instrument + "', so the base never docks at it");
      }
      const long nth = f.integer_or("nth", 1);
      if (nth < 1 || nth > 1000) f.fail("nth", "must be 1..1000");
      x.nth = static_cast<int>(nth);
      x.after_s = f.non_negative_or("after_s", 0.0);
      if (x.after_s > 3600.0) f.fail("after_s", "must be 0..3600 s");
    }
    // One table row per fault kind: its key, its kind, the arm it defaults to (none: it
    // takes no arm), whether it takes ms and whether 0 ms is allowed (0: for good).
    struct FaultKind {
      const char* key;
      HilFault::Kind kind;
      const char* default_arm;
      bool takes_ms, zero_ms_ok;
    };
    static constexpr FaultKind kKinds[] = {
        {"egm_drop", HilFault::Kind::kEgmDrop, "r1", true, false},
        {"ft_stop", HilFault::Kind::kFtStop, nullptr, true, true},
        {"can_bus_off", HilFault::Kind::kCanBusOff, nullptr, true, false},
        {"gripper_timeout", HilFault::Kind::kGripperTimeout, "r2", true, false},
        {"camera_freeze", HilFault::Kind::kCameraFreeze, nullptr, true, false},
        {"instrument_moved", HilFault::Kind::kInstrumentMoved, nullptr, false, false},
        {"mir_abort", HilFault::Kind::kMirAbort, nullptr, false, false},
    };
    const FaultKind* spec = nullptr;
    int kinds = 0;
    for (const FaultKind& k : kKinds)
      if (f.has(k.key)) {
        spec = &k;
        ++kinds;
      }
    if (kinds != 1)
      f.fail("egm_drop",
             "give exactly one fault: egm_drop, ft_stop, can_bus_off, gripper_timeout, camera_freeze, instrument_moved or "
             "mir_abort");
    x.kind = spec->kind;
    const config::YamlReader r = f.child_or_empty(spec->key);
    if (spec->kind == HilFault::Kind::kInstrumentMoved) {
      r.only_keys({"instrument", "dx_mm", "dy_mm", "dyaw_deg"});
      x.instrument = r.text("instrument");
      if (!lab.has_instrument(x.instrument)) r.fail("instrument", "the lab has no instrument '" + x.instrument + "'");
      x.dx_mm = r.number_or("dx_mm", 0.0);
      x.dy_mm = r.number_or("dy_mm", 0.0);
      x.dyaw_deg = r.number_or("dyaw_deg", 0.0);
      if (std::abs(x.dx_mm) > 500 || std::abs(x.dy_mm) > 500) r.fail("dx_mm", "a move of at most 500 mm");
      if (std::abs(x.dyaw_deg) > 90) r.fail("dyaw_deg", "a turn of at most 90 degrees");
      std::ostringstream o;
      o << "instrument_moved " << x.instrument << " by (" << x.dx_mm << ", " << x.dy_mm << ") mm, " << x.dyaw_deg << " deg";
      x.label = o.str();
    } else {
      if (spec->default_arm) r.only_keys({"arm", "ms"});
      else if (spec->takes_ms) r.only_keys({"ms"});
      else r.only_keys({});
      x.label = spec->key;
      if (spec->default_arm) {
        x.arm = r.text_or("arm", spec->default_arm);
        if (x.arm != "r1" && x.arm != "r2") r.fail("arm", "must be r1 or r2, got '" + x.arm + "'");
        x.label += " " + x.arm;
      }
      if (spec->takes_ms) {
        x.ms = spec->zero_ms_ok ? r.non_negative_or("ms", 0.0) : r.positive("ms");
        if (x.ms > 3'600'000.0) r.fail("ms", "must be at most 3600000 (an hour)");
        x.label += x.ms > 0 ? " " + std::to_string(static_cast<long>(x.ms)) + " ms" : " for good";
      }
      if (spec->kind == HilFault::Kind::kMirAbort) x.label += " (the next mission)";
    }
    x.label += x.at_s >= 0 ? " at " + std::to_string(x.at_s) + " s"
                           : " on " + x.on_instrument + "." + x.on_call + " #" + std::to_string(x.nth) +
                                 (x.after_s > 0 ? " + " + std::to_string(x.after_s) + " s" : "");
    out.push_back(x);
  }
  return out;
}

}  // namespace platehand::drivers::sim
