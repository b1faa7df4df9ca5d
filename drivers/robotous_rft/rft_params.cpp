#include "drivers/robotous_rft/rft_params.hpp"

namespace platehand::drivers::robotous_rft {

namespace {
std::uint32_t read_id(const config::YamlReader& p, const std::string& key, std::uint32_t fallback) {
  const long v = p.integer_or(key, static_cast<long>(fallback));
  if (v < 0 || v > 0x7FF) p.fail(key, "must be an 11-bit CAN id (0 to 0x7FF), got " + std::to_string(v));
  return static_cast<std::uint32_t>(v);
}
}  // namespace

RftParams parse_rft_params(const config::YamlReader& p) {
  p.only_keys({"bus", "record", "command_id", "response_id_1", "response_id_2", "force_divisor", "torque_divisor",
               "output_rate_hz", "filter_cutoff_hz", "bias_on_activate", "stale_after_ms", "reply_timeout_ms"});
  RftParams r;
  r.bus = p.text_or("bus", r.bus);
  if (r.bus.empty()) p.fail("bus", "must name a bus, e.g. socketcan:can0");
  r.record = p.text_or("record", "");
  r.ids.command = read_id(p, "command_id", r.ids.command);
  r.ids.response1 = read_id(p, "response_id_1", r.ids.response1);
  r.ids.response2 = read_id(p, "response_id_2", r.ids.response2);
  if (r.ids.response1 == r.ids.response2 || r.ids.command == r.ids.response1 || r.ids.command == r.ids.response2)
    p.fail("response_id_2", "the command id and the two response ids must all differ");
  r.scale.force_divisor = p.positive_or("force_divisor", r.scale.force_divisor);
  r.scale.torque_divisor = p.positive_or("torque_divisor", r.scale.torque_divisor);
  r.output_rate_hz = static_cast<int>(p.integer_or("output_rate_hz", r.output_rate_hz));
  if (!output_rate_code(r.output_rate_hz))
    p.fail("output_rate_hz", "the RFT offers 10, 20, 50, 100, 200, 333, 500 or 1000 Hz, got " + std::to_string(r.output_rate_hz));
  r.filter_cutoff_hz = static_cast<int>(p.integer_or("filter_cutoff_hz", r.filter_cutoff_hz));
  if (!filter_cutoff_code(r.filter_cutoff_hz))
    p.fail("filter_cutoff_hz", "0 (off) or one of 500 300 200 150 100 50 40 30 20 10 5 3 2 1, got " +
                                   std::to_string(r.filter_cutoff_hz));
  r.bias_on_activate = p.boolean_or("bias_on_activate", r.bias_on_activate);
  r.stale_after_ms = p.positive_or("stale_after_ms", r.stale_after_ms);
  if (r.stale_after_ms > 1000.0) p.fail("stale_after_ms", "must be at most 1000 ms");
  r.reply_timeout_ms = p.positive_or("reply_timeout_ms", r.reply_timeout_ms);
  if (r.reply_timeout_ms > 10000.0) p.fail("reply_timeout_ms", "must be at most 10000 ms");
  return r;
}

}  // namespace platehand::drivers::robotous_rft
