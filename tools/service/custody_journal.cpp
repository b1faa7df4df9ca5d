#include "tools/service/custody_journal.hpp"

#include <fcntl.h>
#include <unistd.h>
#include <zlib.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace platehand::app {
namespace {

std::string crc_hex(const std::string& s) {
  const uLong c = crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(s.data()), static_cast<uInt>(s.size()));
  char buf[9];
  std::snprintf(buf, sizeof buf, "%08lx", static_cast<unsigned long>(c));
  return buf;
}

std::string now_utc() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  char out[48];
  std::snprintf(out, sizeof out, "%s.%03dZ", buf, static_cast<int>(ms));
  return out;
}

[[noreturn]] void fail(const std::filesystem::path& file, const std::string& what) {
  throw std::runtime_error("custody journal " + file.string() + ": " + what + " (" + std::strerror(errno) + ")");
}

}  // namespace

CustodyState CustodyJournal::replay(const std::string& text, std::uint64_t* good_bytes) {
  CustodyState st;
  std::size_t pos = 0, good = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const bool last = nl == std::string::npos;
    const std::string line = text.substr(pos, last ? std::string::npos : nl - pos);
    std::string why;
    nlohmann::json j;
    if (last) {
      why = "a torn last record (no newline)";
    } else if (line.size() < 10 || line[8] != ' ') {
      why = "a malformed record";
    } else if (crc_hex(line.substr(9)) != line.substr(0, 8)) {
      why = "a record whose checksum does not match";
    } else {
      try {
        j = nlohmann::json::parse(line.substr(9));
      } catch (const nlohmann::json::exception&) {
        why = "a record that is not JSON";
      }
    }
    if (!why.empty()) {
      const bool at_end = last || nl + 1 >= text.size();
      st.discarded_bytes = text.size() - pos;
      st.warning = why + " at byte " + std::to_string(pos) + (at_end ? " (the last one: power lost mid-write?)" : "") +
                   "; " + std::to_string(st.discarded_bytes) + " bytes from there were ignored";
      break;
    }
    st.records += 1;
    st.last_seq = j.value("seq", st.last_seq + 1);
    st.last_event = j.value("event", "");
    st.last_time_utc = j.value("time", "");
    if (j.contains("plate") && j["plate"].is_string() && j.contains("plate_at") && j["plate_at"].is_string())
      st.plates[j["plate"].get<std::string>()] = {j["plate_at"].get<std::string>(), j.value("stage", 0),
                                                  st.last_event == "run_started"};
    else if (j.contains("plate_at") && j["plate_at"].is_string())
      st.plate_at = j["plate_at"].get<std::string>();
    if (st.last_event == "job_started") st.open_job = j.value("job", "");
    if (st.last_event == "job_finished" && j.value("job", "") == st.open_job) st.open_job.clear();
    pos = nl + 1;
    good = pos;
  }
  if (good_bytes) *good_bytes = good;
  return st;
}

CustodyJournal::CustodyJournal(std::filesystem::path file) : file_(std::move(file)) {
  std::error_code ec;
  if (!file_.parent_path().empty()) std::filesystem::create_directories(file_.parent_path(), ec);
  fd_ = ::open(file_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0640);
  if (fd_ < 0) fail(file_, "cannot open");
  std::string text;
  char buf[65536];
  for (;;) {
    const ssize_t n = ::read(fd_, buf, sizeof buf);
    if (n < 0) fail(file_, "cannot read");
    if (n == 0) break;
    text.append(buf, static_cast<std::size_t>(n));
  }
  std::uint64_t good = 0;
  state_ = replay(text, &good);
  if (good < text.size()) {
    // Cut the torn tail so the next record starts on a line of its own.
    if (::ftruncate(fd_, static_cast<off_t>(good)) != 0 || ::fsync(fd_) != 0) fail(file_, "cannot cut the torn tail");
  }
  if (::lseek(fd_, 0, SEEK_END) < 0) fail(file_, "cannot seek");
}

CustodyJournal::~CustodyJournal() {
  if (fd_ >= 0) ::close(fd_);
}

void CustodyJournal::append(CustodyRecord r) {
  r.seq = state_.last_seq + 1;
  r.time_utc = now_utc();
  nlohmann::json j = {{"seq", r.seq}, {"time", r.time_utc}, {"event", r.event}, {"plate_at", r.plate_at}};
  if (!r.job.empty()) j["job"] = r.job;
  if (!r.plate.empty()) {
    j["plate"] = r.plate;
    j["stage"] = r.stage;
  }
  if (!r.at.empty()) j["at"] = r.at;
  if (r.score >= 0) j["score"] = r.score;
  if (!r.outcome.empty()) j["outcome"] = r.outcome;
  if (!r.detail.empty()) j["detail"] = r.detail;
  const std::string body = j.dump();
  const std::string line = crc_hex(body) + " " + body + "\n";
  std::size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::write(fd_, line.data() + done, line.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail(file_, "cannot append");
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd_) != 0) fail(file_, "cannot fsync");
  state_.records += 1;
  state_.last_seq = r.seq;
  state_.last_event = r.event;
  state_.last_time_utc = r.time_utc;
  if (!r.plate.empty()) state_.plates[r.plate] = {r.plate_at, r.stage, r.event == "run_started"};
  else state_.plate_at = r.plate_at;
  if (r.event == "job_started") state_.open_job = r.job;
  if (r.event == "job_finished" && r.job == state_.open_job) state_.open_job.clear();
}

}  // namespace platehand::app
