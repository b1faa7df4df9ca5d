#include "tools/cli/can_common.hpp"

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <vector>

#include "drivers/canopen_gripper/canopen_codec.hpp"
#include "tools/cli/args.hpp"

namespace platehand::tools {

namespace can = drivers::can;
namespace co = drivers::canopen;
namespace rft = drivers::robotous_rft;

rft::RftIds parse_rft_ids(const std::string& text, const std::string& flag) {
  std::vector<std::uint32_t> ids;
  std::stringstream in(text);
  std::string part;
  while (std::getline(in, part, ',')) {
    errno = 0;
    char* end = nullptr;
    const unsigned long v = std::strtoul(part.c_str(), &end, 0);
    if (part.empty() || *end != '\0' || errno != 0 || v > 0x7FF)
      throw UsageError(flag + " expects three 11-bit ids CMD,RESP1,RESP2 (e.g. 0x64,0x01,0x02), got '" + text + "'");
    ids.push_back(static_cast<std::uint32_t>(v));
  }
  if (ids.size() != 3) throw UsageError(flag + " expects three ids CMD,RESP1,RESP2, got '" + text + "'");
  if (ids[0] == ids[1] || ids[0] == ids[2] || ids[1] == ids[2]) throw UsageError(flag + ": the three ids must differ");
  return rft::RftIds{ids[0], ids[1], ids[2]};
}

std::string frame_text(const can::CanFrame& f) {
  char buf[96];
  int n = std::snprintf(buf, sizeof(buf), f.extended || f.error ? "%08X" : "     %03X", f.error ? f.id | 0x20000000u : f.id);
  n += std::snprintf(buf + n, sizeof(buf) - static_cast<std::size_t>(n), "   [%u] ", f.dlc);
  if (f.remote) {
    std::snprintf(buf + n, sizeof(buf) - static_cast<std::size_t>(n), " remote request");
  } else {
    for (std::uint8_t i = 0; i < f.dlc; ++i)
      n += std::snprintf(buf + n, sizeof(buf) - static_cast<std::size_t>(n), " %02X", f.data[i]);
  }
  return buf;
}

std::string describe_frame(const can::CanFrame& f, const rft::RftIds& ids) {
  char buf[160];
  if (f.error) {
    std::string what = "error frame:";
    if (f.id & 0x40) what += " bus-off";
    if (f.id & 0x100) what += " restarted";
    if (f.id & 0x04) what += " controller";
    if (f.id & 0x08) what += " protocol";
    if (f.id & 0x20) what += " no-ack";
    if (f.id & 0x01) what += " tx-timeout";
    return what;
  }
  if (f.extended) return "";
  if (f.id == ids.command && f.dlc >= 1) {
    static const std::pair<std::uint8_t, const char*> kNames[] = {
        {0x01, "product name"}, {0x02, "serial number"}, {0x03, "firmware version"}, {0x08, "set filter"},
        {0x0A, "one sample"},   {0x0B, "start streaming"}, {0x0C, "stop streaming"}, {0x0F, "set output rate"},
        {0x11, "set bias"},     {0x12, "overload count"}};
    const char* name = "unknown";
    for (const auto& [code, text] : kNames)
      if (code == f.data[0]) name = text;
    std::snprintf(buf, sizeof(buf), "RFT command 0x%02X %s", f.data[0], name);
    return buf;
  }
  if (f.id == ids.response1) return "RFT reply, first half";
  if (f.id == ids.response2) return "RFT reply, second half";
  const std::uint32_t base = f.id & 0x780, node = f.id & 0x7F;
  if (f.id == co::kNmtId && f.dlc == 2) {
    std::snprintf(buf, sizeof(buf), "NMT 0x%02X to node %u", f.data[0], f.data[1]);
    return buf;
  }
  if (f.id == co::kSyncId) return "SYNC";
  if (node == 0) return "";
  switch (base) {
    case co::kEmcyBase: {
      co::Emcy e;
      if (co::decode_emcy(f, static_cast<std::uint8_t>(node), e) == co::DecodeResult::kOk)
        std::snprintf(buf, sizeof(buf), "EMCY node %u: error 0x%04X register 0x%02X", node, e.error_code, e.error_register);
      else
        std::snprintf(buf, sizeof(buf), "EMCY node %u (malformed)", node);
      return buf;
    }
    case co::kTpdo1Base: case co::kTpdo2Base:
      std::snprintf(buf, sizeof(buf), "TPDO%u node %u", base == co::kTpdo1Base ? 1 : 2, node);
      return buf;
    case co::kRpdo1Base: case co::kRpdo2Base:
      std::snprintf(buf, sizeof(buf), "RPDO%u node %u", base == co::kRpdo1Base ? 1 : 2, node);
      return buf;
    case co::kSdoTxBase: {
      co::SdoResponse r;
      if (co::decode_sdo_response(f, static_cast<std::uint8_t>(node), r) != co::DecodeResult::kOk) return "SDO response (malformed)";
      if (r.abort)
        std::snprintf(buf, sizeof(buf), "SDO abort node %u 0x%04X:%02X: 0x%08X %s", node, r.index, r.subindex, r.abort_code,
                      co::sdo_abort_text(r.abort_code));
      else if (r.upload)
        std::snprintf(buf, sizeof(buf), "SDO read reply node %u 0x%04X:%02X = %u", node, r.index, r.subindex, r.value);
      else
        std::snprintf(buf, sizeof(buf), "SDO write ack node %u 0x%04X:%02X", node, r.index, r.subindex);
      return buf;
    }
    case co::kSdoRxBase: {
      co::SdoRequest q;
      if (co::decode_sdo_request(f, static_cast<std::uint8_t>(node), q) != co::DecodeResult::kOk) return "SDO request (malformed)";
      if (q.upload) std::snprintf(buf, sizeof(buf), "SDO read node %u 0x%04X:%02X", node, q.index, q.subindex);
      else std::snprintf(buf, sizeof(buf), "SDO write node %u 0x%04X:%02X = %u", node, q.index, q.subindex, q.value);
      return buf;
    }
    case co::kHeartbeatBase: {
      std::uint8_t s = 0;
      if (co::decode_heartbeat(f, static_cast<std::uint8_t>(node), s) != co::DecodeResult::kOk) return "heartbeat (malformed)";
      std::snprintf(buf, sizeof(buf), "heartbeat node %u: %s", node, co::nmt_state_name(s));
      return buf;
    }
    default: return "";
  }
}

}  // namespace platehand::tools
