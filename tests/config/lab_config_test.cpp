#include "config/lab_config.hpp"

#include <fstream>
#include <regex>

#include <gtest/gtest.h>

namespace platehand::config {
namespace {

void expect_error(const std::string& yaml, const std::string& key, const std::string& reason) {
  try {
    load_lab_config_text(yaml, "lab_test.yaml");
    FAIL() << "expected an error at " << key;
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "lab_test.yaml");
    EXPECT_EQ(e.key(), key) << e.what();
    EXPECT_NE(std::string(e.what()).find(reason), std::string::npos) << e.what();
  }
}

std::string replace(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

TEST(LabConfig, BuiltInLabIsTheStudysRoom) {
  const LabConfig lab = default_lab_config();
  EXPECT_EQ(lab.stations.size(), 5u);
  EXPECT_EQ(lab.instruments.size(), 5u);
  EXPECT_EQ(lab.protocol.size(), 11u);
  EXPECT_EQ(lab.protocol.front().station, "storage");
  EXPECT_EQ(lab.protocol.back().station, "discard");
  EXPECT_EQ(lab.instrument("pipetting_station").boxes.size(), 2u);  // the bolted-on shell
  EXPECT_NEAR(lab.base.slam_error_m, 0.050, 1e-12);
  EXPECT_NEAR(lab.base.vl_error_m, 0.010, 1e-12);
  EXPECT_NO_THROW(load_lab_config_text(mockup_lab_yaml(), "mockup"));
}

TEST(LabConfig, UnknownInstrumentInAProtocolStep) {
  expect_error(replace(default_lab_yaml(), "{station: plate_reader, action: run}", "{station: centrifuge, action: run}"),
               "protocol[8].station", "unknown station 'centrifuge'");
}

TEST(LabConfig, UnknownInstrumentAtAStation) {
  expect_error(replace(default_lab_yaml(), "instrument: plate_sealer}", "instrument: sealer9000}"), "stations[2].instrument",
               "unknown instrument 'sealer9000'");
}

TEST(LabConfig, MissingMarkerId) {
  expect_error(replace(default_lab_yaml(), "marker: {id: 4, size_mm: 40,", "marker: {size_mm: 40,"), "instruments[2].marker.id",
               "missing");
}

TEST(LabConfig, TouchPointsNotOnTheNamedFaces) {
  expect_error(replace(default_lab_yaml(), "    touch: {points_per_face: [3, 2, 1], spacing_mm: 40, inset_mm: 12, depth_mm: 12}\n    handover: {xyz_mm: [-230",
                       "    touch: {points_per_face: [3, 2, 1], spacing_mm: 80, inset_mm: 12, depth_mm: 12}\n    handover: {xyz_mm: [-230"),
               "instruments[1].touch.points_per_face", "not on that face");
}

TEST(LabConfig, NegativeSizes) {
  expect_error(replace(default_lab_yaml(), "box_mm: [320, 240, 220]", "box_mm: [320, -240, 220]"), "instruments[2].box_mm[1]",
               "must be > 0 and <= 10000 mm, got -240");
  expect_error(replace(default_lab_yaml(), "speed_mm_s: 400", "speed_mm_s: -400"), "base.speed_mm_s", "must be > 0");
  expect_error(replace(default_lab_yaml(), "marker: {id: 4,", "marker: {id: 600, family: apriltag_36h11,"), "instruments[2].marker.id",
               "apriltag_36h11 has ids 0 to 586");
  expect_error(replace(default_lab_yaml(), "marker: {id: 4,", "marker: {id: 12, family: stag_hd21,"), "instruments[2].marker.id",
               "stag_hd21 has ids 0 to 11");
  expect_error(replace(default_lab_yaml(), "marker: {id: 4,", "marker: {id: 4, family: stag_hd12,"), "instruments[2].marker.family",
               "unknown marker family");
  expect_error(replace(default_lab_yaml(), "marker: {id: 4,", "marker: {id: 30000,"), "instruments[2].marker.id", "22308");
  expect_error(replace(default_lab_yaml(), "pocket_mm: [129.5, 87.0]", "pocket_mm: [100, 87.0]"),
               "instruments[2].nest.pocket_mm", "larger than the ANSI/SLAS plate");
}

TEST(LabConfig, BadActionAndFileErrors) {
  expect_error(replace(default_lab_yaml(), "{station: discard, action: place}", "{station: discard, action: throw}"),
               "protocol[10].action", "one of pick, place, run");
  EXPECT_THROW(load_lab_config("/nonexistent/lab.yaml"), ConfigError);
}

TEST(LabConfig, TwoInstrumentsWithOneMarkerIdAreAnError) {
  expect_error(replace(default_lab_yaml(), "marker: {id: 4,", "marker: {id: 3,"), "instruments[2].marker.id", "already");
}

TEST(LabConfig, AUserLabFileChangesOnlyTheKeysItNames) {
  const std::string path = ::testing::TempDir() + "/one_key_lab.yaml";
  { std::ofstream(path) << "residual_threshold_mm: 0.3\n"; }
  const LabConfig lab = load_lab_config(path);
  EXPECT_NEAR(lab.residual_threshold_m, 0.0003, 1e-12);
  EXPECT_EQ(lab.instruments.size(), default_lab_config().instruments.size());
  EXPECT_EQ(lab.protocol.size(), default_lab_config().protocol.size());
}

}  // namespace
}  // namespace platehand::config
