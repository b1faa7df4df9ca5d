#pragma once
// The plate's custody, journalled so it survives a crash: every change is one line
// `<crc32 hex> <json>` appended and fsync'ed before the controller moves again. Replay
// takes the last good record; a torn last line (power lost mid-write) is detected by its
// missing newline or checksum, reported, and cut off so the next append starts clean.
// Non-RT.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>

namespace platehand::app {

struct CustodyRecord {
  std::uint64_t seq = 0;       // set by append
  std::string time_utc;        // set by append (ISO 8601)
  std::string job;             // the job it belongs to, if any
  // job_started, picked, placed, held_in_r2, parked, job_finished, resolved
  std::string event;
  std::string at;              // the instrument it happened at
  std::string plate_at;        // where the plate is after this record: an instrument, "R2" or "none"
  // A batch's plate: its id, and `plate_at` is that plate's place ("instrument" or
  // "instrument[slot]" or "R2"), `stage` the index in its workflow of where it is (or, in
  // R2, of where it came from). Records without a plate are the one-plate jobs'.
  std::string plate;
  int stage = -1;
  double score = -1.0;         // placements judged by a referee
  std::string outcome;         // the step's or the job's outcome
  std::string detail;
};

struct BatchPlatePlace {
  std::string at;   // "instrument", "instrument[slot]" or "R2"
  int stage = 0;    // in the plate's workflow
  bool ran = false; // the instrument's run for it there was started (event run_started)
};

struct CustodyState {
  std::string plate_at;        // "" while the journal is empty (nothing known: the lab's start)
  std::map<std::string, BatchPlatePlace> plates;  // a batch's plates, by id, as last journalled
  std::string open_job;        // a job started and never finished: interrupted
  std::string last_event;
  std::string last_time_utc;
  std::uint64_t records = 0;
  std::uint64_t last_seq = 0;
  std::string warning;         // a torn or corrupt tail, when one was found
  std::uint64_t discarded_bytes = 0;

  // The batch plate last journalled in R2, or "" (R2 holds at most one).
  std::string batch_plate_in_r2() const {
    for (const auto& [id, place] : plates)
      if (place.at == "R2") return id;
    return {};
  }
};

class CustodyJournal {
 public:
  // Opens (creating) `file`, replays it and cuts a torn tail off. Throws std::runtime_error
  // naming the file when it cannot be read or written.
  explicit CustodyJournal(std::filesystem::path file);
  ~CustodyJournal();
  CustodyJournal(const CustodyJournal&) = delete;
  CustodyJournal& operator=(const CustodyJournal&) = delete;

  const CustodyState& state() const noexcept { return state_; }
  const std::filesystem::path& file() const noexcept { return file_; }
  // Appends and fsyncs; returns when the record is on disk. Throws std::runtime_error.
  void append(CustodyRecord record);

  // Replays journal text; `good_bytes` is where the last good record ends.
  static CustodyState replay(const std::string& text, std::uint64_t* good_bytes = nullptr);

 private:
  std::filesystem::path file_;
  int fd_ = -1;
  CustodyState state_;
};

}  // namespace platehand::app
