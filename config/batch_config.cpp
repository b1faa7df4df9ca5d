#include "config/batch_config.hpp"

#include <cstdio>
#include <map>
#include <set>

namespace platehand::config {

std::vector<std::string> protocol_workflow(const LabConfig& lab) {
  std::vector<std::string> route;
  bool holding = false;
  for (std::size_t k = 0; k < lab.protocol.size(); ++k) {
    const ProtocolStep& step = lab.protocol[k];
    const std::string key = "protocol[" + std::to_string(k) + "]";
    if (step.action == StepAction::kPick) {
      if (holding) throw ConfigError(lab.source, key, "a pick while the robot holds the plate");
      if (route.empty()) route.push_back(step.station);
      else if (route.back() != step.station) throw ConfigError(lab.source, key, "a pick where the plate is not");
      holding = true;
    } else if (step.action == StepAction::kPlace) {
      if (!holding) throw ConfigError(lab.source, key, "a place with no plate in hand");
      route.push_back(step.station);
      holding = false;
    }
  }
  if (holding) throw ConfigError(lab.source, "protocol", "it ends with the plate in hand");
  if (route.size() < 2) throw ConfigError(lab.source, "protocol", "a plate's route needs a pick and a place");
  return route;
}

namespace {

bool is_store(const InstrumentConfig& inst) { return inst.kind != InstrumentKind::kProcessor; }

}  // namespace

// The checks and the slots left to choose, for a file, a generated or a resumed batch alike.
void check_batch(BatchConfig& batch, const LabConfig& lab) {
  if (batch.plates.empty()) throw ConfigError(batch.source, "plates", "needs at least one plate");
  if (batch.plates.size() > 64) throw ConfigError(batch.source, "plates", "at most 64 plates in one batch");
  std::set<std::string> ids;
  std::map<std::string, std::set<int>> taken;  // per starting instrument: its slots (-1: the nest)
  for (std::size_t i = 0; i < batch.plates.size(); ++i) {
    BatchPlateConfig& p = batch.plates[i];
    const std::string key = "plates[" + std::to_string(i) + "]";
    if (p.id.empty()) throw ConfigError(batch.source, key + ".id", "must not be empty");
    if (!ids.insert(p.id).second) throw ConfigError(batch.source, key + ".id", "plate " + p.id + " is named twice");
    if (p.workflow.size() < 2) throw ConfigError(batch.source, key + ".workflow", "needs at least two stations (where it starts, where it goes)");
    for (std::size_t k = 0; k < p.workflow.size(); ++k) {
      const std::string wkey = key + ".workflow[" + std::to_string(k) + "]";
      bool known = false;
      for (const StationConfig& st : lab.stations) known = known || st.name == p.workflow[k];
      if (!known) {
        std::string names;
        for (const StationConfig& st : lab.stations) names += (names.empty() ? "" : ", ") + st.name;
        throw ConfigError(batch.source, wkey, "no station '" + p.workflow[k] + "' in the lab (it has: " + names + ")");
      }
      if (k > 0 && p.workflow[k] == p.workflow[k - 1]) throw ConfigError(batch.source, wkey, "the plate is at " + p.workflow[k] + " already");
    }
    const bool done = p.stage + 1 == static_cast<int>(p.workflow.size());  // a resumed batch's finished plate
    if (p.stage < 0 || p.stage >= static_cast<int>(p.workflow.size()) || (done && p.in_r2))
      throw ConfigError(batch.source, key + ".stage", "outside the plate's workflow");
    if (p.in_r2) {
      if (p.slot >= 0) throw ConfigError(batch.source, key + ".slot", "R2 holds the plate: it has no slot");
      for (std::size_t j = 0; j < i; ++j)
        if (batch.plates[j].in_r2) throw ConfigError(batch.source, key, "R2 holds " + batch.plates[j].id + " already");
      continue;
    }
    const std::string start_station = p.workflow[static_cast<std::size_t>(p.stage)];
    const InstrumentConfig& start = lab.instrument(lab.station(start_station).instrument);
    if (start.kind == InstrumentKind::kDiscard && !done)
      throw ConfigError(batch.source, key + ".workflow[" + std::to_string(p.stage) + "]",
                        "a plate cannot start in a discard (" + start.name + ")");
    if (p.needs_run && is_store(start))
      throw ConfigError(batch.source, key + ".needs_run", start.name + " is a store: it runs nothing");
    std::set<int>& used = taken[start.name];
    if (!is_store(start)) {
      if (p.slot >= 0) throw ConfigError(batch.source, key + ".slot", start.name + " is a processor: its one site has no slots");
      if (used.count(-1)) throw ConfigError(batch.source, key, "two plates start in " + start.name + "'s one site");
      used.insert(-1);
      continue;
    }
    if (p.slot >= start.slots)
      throw ConfigError(batch.source, key + ".slot", start.name + " has slots 0 to " + std::to_string(start.slots - 1));
    if (p.slot >= 0 && !used.insert(p.slot).second)
      throw ConfigError(batch.source, key + ".slot", start.name + " slot " + std::to_string(p.slot) + " holds another plate of the batch");
  }
  for (std::size_t i = 0; i < batch.plates.size(); ++i) {  // the slots left to choose, lowest free first
    BatchPlateConfig& p = batch.plates[i];
    if (p.in_r2) continue;
    const InstrumentConfig& start = lab.instrument(lab.station(p.workflow[static_cast<std::size_t>(p.stage)]).instrument);
    if (!is_store(start) || p.slot >= 0) continue;
    std::set<int>& used = taken[start.name];
    int k = 0;
    while (used.count(k)) ++k;
    if (k >= start.slots)
      throw ConfigError(batch.source, "plates[" + std::to_string(i) + "]",
                        "more plates start in " + start.name + " than its " + std::to_string(start.slots) + " slots");
    used.insert(k);
    p.slot = k;
  }
}

namespace {

BatchConfig parse(const YamlReader& root, const LabConfig& lab) {
  BatchConfig batch;
  batch.source = root.file();
  root.only_keys({"plates"});
  const std::vector<std::string> protocol = root.sequence("plates").empty() ? std::vector<std::string>{} : protocol_workflow(lab);
  for (const YamlReader& r : root.sequence("plates")) {
    r.only_keys({"id", "workflow", "slot"});
    BatchPlateConfig p;
    const YAML::Node id = r.node()["id"];
    if (!id || !id.IsScalar()) r.fail("id", "required: the plate's id (its barcode)");
    p.id = id.as<std::string>();
    if (r.has("workflow")) {
      const YAML::Node w = r.node()["workflow"];
      if (!w.IsSequence()) r.fail("workflow", "expected a list of station names");
      for (std::size_t k = 0; k < w.size(); ++k) {
        if (!w[k].IsScalar()) r.fail("workflow[" + std::to_string(k) + "]", "expected a station name");
        p.workflow.push_back(w[k].as<std::string>());
      }
    } else {
      p.workflow = protocol;
    }
    const long slot = r.integer_or("slot", -1);
    if (r.has("slot") && (slot < 0 || slot > 63)) r.fail("slot", "must be 0 .. 63");
    p.slot = static_cast<int>(slot);
    batch.plates.push_back(std::move(p));
  }
  check_batch(batch, lab);
  return batch;
}

}  // namespace

BatchConfig load_batch_config(const std::string& path, const LabConfig& lab) { return parse(YamlReader::from_file(path), lab); }

BatchConfig batch_config_from_json_text(const std::string& json_text, const std::string& label, const LabConfig& lab) {
  YAML::Node node;
  try {
    node = YAML::Load(json_text);  // JSON is YAML
  } catch (const YAML::Exception& e) {
    throw ConfigError(label, "", std::string("not JSON: ") + e.what());
  }
  if (node.IsScalar()) {
    long n = 0;
    try {
      n = node.as<long>();
    } catch (const YAML::Exception&) {
      throw ConfigError(label, "", "a plate count (1 .. 64) or {\"plates\": [...]}");
    }
    if (n < 1 || n > 64) throw ConfigError(label, "", "a batch of 1 .. 64 plates");
    BatchConfig b = protocol_batch_config(lab, static_cast<int>(n));
    b.source = label;
    return b;
  }
  if (!node.IsMap()) throw ConfigError(label, "", "a plate count (1 .. 64) or {\"plates\": [...]}");
  return parse(YamlReader::from_text(json_text, label), lab);
}

BatchConfig load_batch_config_text(const std::string& text, const std::string& label, const LabConfig& lab) {
  return parse(YamlReader::from_text(text, label), lab);
}

BatchConfig protocol_batch_config(const LabConfig& lab, int count) {
  BatchConfig batch;
  batch.source = "--plates";
  if (count < 1 || count > 64) throw ConfigError(batch.source, "", "must be 1 .. 64 plates");
  const std::vector<std::string> route = protocol_workflow(lab);
  for (int i = 1; i <= count; ++i) {
    char id[16];
    std::snprintf(id, sizeof(id), "P%03d", i);
    batch.plates.push_back({id, route, -1});
  }
  check_batch(batch, lab);
  return batch;
}

}  // namespace platehand::config
