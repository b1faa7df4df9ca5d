#include "tools/service/custody_journal.hpp"

#include <unistd.h>

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

namespace platehand::app {
namespace {

CustodyRecord record(const std::string& job, const std::string& event, const std::string& at, const std::string& plate_at,
                     const std::string& outcome = {}) {
  CustodyRecord r;
  r.job = job;
  r.event = event;
  r.at = at;
  r.plate_at = plate_at;
  r.outcome = outcome;
  return r;
}

std::filesystem::path fresh_file(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("platehand-journal-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto file = dir / name;
  std::filesystem::remove(file);
  return file;
}

std::string read_all(const std::filesystem::path& f) {
  std::ifstream in(f);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(CustodyJournal, ReplaysTheLastPlateAndTheOpenJob) {
  const auto file = fresh_file("replay.journal");
  {
    CustodyJournal j(file);
    EXPECT_EQ(j.state().records, 0u);
    j.append(record("job-1", "job_started", "", "plate_storage"));
    j.append(record("job-1", "picked", "plate_storage", "R2"));
  }
  CustodyJournal again(file);
  EXPECT_EQ(again.state().records, 2u);
  EXPECT_EQ(again.state().plate_at, "R2");
  EXPECT_EQ(again.state().open_job, "job-1");
  EXPECT_TRUE(again.state().warning.empty());
  again.append(record("job-1", "job_finished", "", "R2", "interrupted"));
  EXPECT_TRUE(again.state().open_job.empty());
  EXPECT_EQ(again.state().last_seq, 3u);
}

TEST(CustodyJournal, ATornTailIsReportedAndCutNeverParsed) {
  const auto file = fresh_file("torn.journal");
  {
    CustodyJournal j(file);
    j.append(record("job-2", "job_started", "", "plate_storage"));
    j.append(record("job-2", "picked", "plate_storage", "R2"));
  }
  const std::string good = read_all(file);
  // Power lost mid-write: a record with the right shape but no newline, plausibly "placed".
  std::ofstream(file, std::ios::app) << "00000000 {\"event\":\"placed\",\"plate_at\":\"plate_sealer\"";
  {
    CustodyJournal j(file);
    EXPECT_EQ(j.state().plate_at, "R2");
    EXPECT_NE(j.state().warning.find("torn"), std::string::npos) << j.state().warning;
    EXPECT_EQ(read_all(file), good);  // cut back to the last good record
    j.append(record("job-2", "parked", "", "R2"));
  }
  CustodyJournal after(file);
  EXPECT_TRUE(after.state().warning.empty()) << after.state().warning;
  EXPECT_EQ(after.state().records, 3u);
}

TEST(CustodyJournal, AChecksumMismatchIsNotTrusted) {
  std::string text;
  {
    const auto file = fresh_file("crc.journal");
    CustodyJournal j(file);
    j.append(record("job-3", "job_started", "", "plate_storage"));
    j.append(record("job-3", "picked", "plate_storage", "R2"));
    text = read_all(file);
  }
  // Flip one byte in the second record's JSON: its checksum no longer matches.
  const auto second = text.find('\n') + 1;
  text[text.find("R2", second)] = 'X';
  const CustodyState st = CustodyJournal::replay(text);
  EXPECT_EQ(st.records, 1u);
  EXPECT_EQ(st.plate_at, "plate_storage");
  EXPECT_NE(st.warning.find("checksum"), std::string::npos) << st.warning;
}

}  // namespace
}  // namespace platehand::app
