#include <gtest/gtest.h>

#include "config/batch_config.hpp"

namespace platehand::config {
namespace {

const LabConfig& lab() {
  static const LabConfig l = default_lab_config();
  return l;
}

// The error's key and reason, for a batch file that must be refused.
std::string refusal(const std::string& text) {
  try {
    (void)load_batch_config_text(text, "batch.yaml", lab());
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "accepted: " << text;
  return "";
}

TEST(BatchConfig, ProtocolCopiesTakeTheLowestSlotsInStorage) {
  const BatchConfig b = protocol_batch_config(lab(), 3);
  ASSERT_EQ(b.plates.size(), 3u);
  EXPECT_EQ(b.plates[0].id, "P001");
  EXPECT_EQ(b.plates[2].id, "P003");
  const std::vector<std::string> route{"storage", "pipetting_station", "plate_sealer", "plate_reader", "discard"};
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(b.plates[static_cast<std::size_t>(i)].workflow, route);
    EXPECT_EQ(b.plates[static_cast<std::size_t>(i)].slot, i);
  }
  EXPECT_THROW(protocol_batch_config(lab(), 0), ConfigError);
  EXPECT_THROW(protocol_batch_config(lab(), 13), ConfigError);  // storage has 12 slots
}

TEST(BatchConfig, AFileNamesIdsWorkflowsAndSlots) {
  const BatchConfig b = load_batch_config_text(
      "plates:\n"
      "  - {id: BC1, slot: 0}\n"
      "  - {id: BC2}\n"
      "  - {id: BC3, slot: 7, workflow: [storage, plate_reader, discard]}\n",
      "batch.yaml", lab());
  ASSERT_EQ(b.plates.size(), 3u);
  EXPECT_EQ(b.plates[1].slot, 1);  // the lowest one free
  EXPECT_EQ(b.plates[2].slot, 7);
  EXPECT_EQ(b.plates[2].workflow, (std::vector<std::string>{"storage", "plate_reader", "discard"}));
  EXPECT_EQ(b.plates[1].workflow.size(), 5u);  // the lab's protocol
}

TEST(BatchConfig, BadFilesAreRefusedNamingTheKey) {
  EXPECT_NE(refusal("plates: []\n").find("plates: needs at least one plate"), std::string::npos);
  EXPECT_NE(refusal("plate: []\n").find("plate"), std::string::npos);
  EXPECT_NE(refusal("plates:\n  - {slot: 1}\n").find("plates[0].id"), std::string::npos);
  EXPECT_NE(refusal("plates:\n  - {id: A}\n  - {id: A}\n").find("plates[1].id: plate A is named twice"), std::string::npos);
  EXPECT_NE(refusal("plates:\n  - {id: A, workflow: [storage, oven, discard]}\n").find("plates[0].workflow[1]: no station 'oven'"),
            std::string::npos);
  EXPECT_NE(refusal("plates:\n  - {id: A, workflow: [storage]}\n").find("plates[0].workflow"), std::string::npos);
  EXPECT_NE(refusal("plates:\n  - {id: A, workflow: [storage, storage, discard]}\n").find("plates[0].workflow[1]"),
            std::string::npos);
  EXPECT_NE(refusal("plates:\n  - {id: A, workflow: [discard, storage]}\n").find("cannot start in a discard"), std::string::npos);
  EXPECT_NE(refusal("plates:\n  - {id: A, slot: 12}\n").find("plates[0].slot"), std::string::npos);
  EXPECT_NE(refusal("plates:\n  - {id: A, slot: -2}\n").find("plates[0].slot"), std::string::npos);
  EXPECT_NE(refusal("plates:\n  - {id: A, slot: 3}\n  - {id: B, slot: 3}\n").find("plates[1].slot"), std::string::npos);
  EXPECT_NE(refusal("plates:\n  - {id: A, slot: 0, workflow: [plate_sealer, discard]}\n").find("is a processor"), std::string::npos);
  EXPECT_NE(refusal("plates:\n  - {id: A, workflow: [plate_sealer, discard]}\n  - {id: B, workflow: [plate_sealer, discard]}\n")
                .find("two plates start in"),
            std::string::npos);
  EXPECT_NE(refusal("plates:\n  - {id: A, colour: red}\n").find("colour"), std::string::npos);
  std::string thirteen = "plates:\n";
  for (int i = 0; i < 13; ++i) thirteen += "  - {id: P" + std::to_string(i) + "}\n";
  EXPECT_NE(refusal(thirteen).find("more plates start in plate_storage than its 12 slots"), std::string::npos);
}

}  // namespace
}  // namespace platehand::config
