#pragma once
// A batch: the plates one job moves, each with its id (barcode), its workflow (the
// stations it visits, the first where it starts, the last where it ends) and, in a store,
// the slot it starts in. `platehand run --batch FILE`, the service's batch jobs.
// Non-RT; errors are ConfigError naming the file, the key and the reason.
//
//   plates:
//     - {id: BC0001}                                  # the lab's protocol, the lowest free slot
//     - {id: BC0002, slot: 5}
//     - {id: BC0003, workflow: [storage, pipetting, reader, discard]}
#include <string>
#include <vector>

#include "config/lab_config.hpp"

namespace platehand::config {

struct BatchPlateConfig {
  std::string id;
  std::vector<std::string> workflow;  // station names; the lab's protocol's when the file names none
  int slot = -1;                      // in its first station's store; -1: the lowest one free
  // A batch resumed part way (the service's resume, from custody): the plate is at
  // workflow[stage] (in `slot` there; the last stage: it is done), or R2 holds it on its
  // way from workflow[stage] on.
  int stage = 0;
  bool in_r2 = false;
  bool needs_run = false;  // at a processor whose run for it was never started
};

struct BatchConfig {
  std::string source;
  std::vector<BatchPlateConfig> plates;
};

// The stations the lab's protocol takes a plate through (its first pick, then each place);
// ConfigError naming protocol[k] when the protocol is no plate's path.
std::vector<std::string> protocol_workflow(const LabConfig& lab);

// Checked against the lab: ids unique and non-empty, every station the lab's, at least
// two of them and no station twice in a row, the first a store (storage) or a processor,
// slots only in a store and inside it, no two plates in one slot or nest, no more
// plates starting in a store than it has slots. Slots left -1 are filled in, lowest first.
BatchConfig load_batch_config(const std::string& path, const LabConfig& lab);
BatchConfig load_batch_config_text(const std::string& text, const std::string& label, const LabConfig& lab);
// `count` plates P001, P002, ... on the lab's protocol (1 .. 64).
BatchConfig protocol_batch_config(const LabConfig& lab, int count);
// A batch as JSON (the service's job API): an integer N is protocol_batch_config's N, an
// object is a batch file's document ({"plates": [...]}); errors name `label`'s keys.
BatchConfig batch_config_from_json_text(const std::string& json_text, const std::string& label, const LabConfig& lab);
// The checks of a resumed batch (stages, R2) and the slots left to fill; throws ConfigError.
void check_batch(BatchConfig& batch, const LabConfig& lab);

}  // namespace platehand::config
