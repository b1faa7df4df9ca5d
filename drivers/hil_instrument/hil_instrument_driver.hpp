#pragma once
// One instrument of `platehand hil`'s world, reached over the HIL instrument interface
// (hil_instrument_protocol.hpp) with cpp-httplib. Each call is one blocking request on the
// caller's (the executor's job) thread. A request that fails or an answer that does not
// decode is InstrumentError::kCommunication, with last_error() saying why, and is counted.
// Non-RT.
#include <cstdint>
#include <memory>
#include <string>

#include "drivers/hil_instrument/hil_instrument_params.hpp"
#include "hal/instrument.hpp"
#include "rt/clock.hpp"

namespace platehand::drivers::hil_instrument {

class HilInstrumentDriver final : public hal::InstrumentInterface {
 public:
  HilInstrumentDriver(const HilInstrumentParams& params, std::string instrument, const rt::Clock& clock);
  ~HilInstrumentDriver() override;

  hal::InstrumentError prepare_for_input(int position) override { return call("prepare_for_input", position); }
  hal::InstrumentError labware_delivered() override { return call("labware_delivered"); }
  hal::InstrumentError start_run() override { return call("start_run"); }
  hal::InstrumentError prepare_for_output(int position) override { return call("prepare_for_output", position); }
  hal::InstrumentError labware_removed() override { return call("labware_removed"); }
  hal::InstrumentError report_fault() override { return call("report_fault"); }
  hal::InstrumentStatus status() override;
  // Faulted after kMaxFailedRequests failed requests in a row, or kLinkLostAfterS without
  // an answer; quiet for kIdlePollS, it asks for the status first (an idle instrument).
  hal::LinkHealth health() override;
  static constexpr int kMaxFailedRequests = 3;
  static constexpr double kLinkLostAfterS = 5.0;
  static constexpr double kIdlePollS = 1.0;

  std::string last_error() const override { return last_error_; }
  std::uint64_t failed_requests() const noexcept { return failed_requests_; }

 private:
  struct Http;
  // configure: the server must list this instrument.
  hal::CallbackReturn on_configure() override;
  hal::CallbackReturn on_cleanup() override;
  hal::InstrumentError call(const char* name, int position = -1);  // -1: a call without a position
  bool request(bool post, const std::string& path, std::string& answer, const std::string& body = "{}");

  HilInstrumentParams params_;
  std::string instrument_;
  const rt::Clock& clock_;
  std::unique_ptr<Http> http_;
  std::string last_error_;
  std::uint64_t failed_requests_ = 0;
  int failed_in_a_row_ = 0;
  std::int64_t last_answer_ns_ = 0;   // the last good answer (0: none yet)
  std::int64_t last_request_ns_ = 0;
};

}  // namespace platehand::drivers::hil_instrument
