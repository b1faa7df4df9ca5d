// Encode and decode cost per frame of every CAN wire format.
#include <benchmark/benchmark.h>

#include "drivers/can/candump_log.hpp"
#include "drivers/can/udp_multicast_protocol.hpp"
#include "drivers/canopen_gripper/canopen_codec.hpp"
#include "drivers/robotous_rft/rft_codec.hpp"

namespace {
using namespace platehand::drivers;

void BM_RftEncodeWrenchReply(benchmark::State& state) {
  platehand::hal::Vector6d w;
  w << 1.2, -3.4, 5.6, 0.01, -0.02, 0.03;
  for (auto _ : state) {
    auto frames = robotous_rft::encode_reply({}, robotous_rft::encode_wrench_reply(robotous_rft::Command::kStartStreaming, w, {}, 0));
    benchmark::DoNotOptimize(frames);
  }
}
BENCHMARK(BM_RftEncodeWrenchReply);

void BM_RftAssembleAndDecode(benchmark::State& state) {
  platehand::hal::Vector6d w = platehand::hal::Vector6d::Constant(2.5);
  const auto frames = robotous_rft::encode_reply({}, robotous_rft::encode_wrench_reply(robotous_rft::Command::kStartStreaming, w, {}, 0));
  robotous_rft::ReplyAssembler a;
  for (auto _ : state) {
    (void)a.feed(frames[0]);
    if (a.feed(frames[1]) == robotous_rft::AssembleResult::kComplete)
      benchmark::DoNotOptimize(robotous_rft::decode_wrench(a.reply(), {}));
  }
  state.SetItemsProcessed(state.iterations() * 2);  // frames
}
BENCHMARK(BM_RftAssembleAndDecode);

canopen::PdoMapping status_mapping() {
  canopen::PdoMapping m;
  m.objects[0] = {canopen::kStatusword, 0, 16};
  m.objects[1] = {canopen::kPositionActual, 0, 32};
  m.count = 2;
  return m;
}

void BM_CanopenPdoPack(benchmark::State& state) {
  const auto m = status_mapping();
  can::CanFrame f;
  for (auto _ : state) {
    canopen::pack_pdo(m, {0x1237, 8548}, f);
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_CanopenPdoPack);

void BM_CanopenPdoUnpack(benchmark::State& state) {
  const auto m = status_mapping();
  can::CanFrame f;
  canopen::pack_pdo(m, {0x1237, 8548}, f);
  std::array<std::int64_t, 8> v{};
  for (auto _ : state) benchmark::DoNotOptimize(canopen::unpack_pdo(m, f, v));
}
BENCHMARK(BM_CanopenPdoUnpack);

void BM_CanopenSdoResponseDecode(benchmark::State& state) {
  canopen::SdoResponse r;
  r.upload = true;
  r.index = 0x6064;
  r.value = 8548;
  r.size = 4;
  const can::CanFrame f = canopen::encode_sdo_response(1, r);
  canopen::SdoResponse out;
  for (auto _ : state) benchmark::DoNotOptimize(canopen::decode_sdo_response(f, 1, out));
}
BENCHMARK(BM_CanopenSdoResponseDecode);

void BM_UdpDatagramEncode(benchmark::State& state) {
  const can::CanFrame f = can::make_frame(0x181, {1, 2, 3, 4, 5, 6, 7, 8});
  char buf[can::udp_wire::kMaxDatagramBytes];
  for (auto _ : state) benchmark::DoNotOptimize(can::udp_wire::encode(f, 1.0, buf));
}
BENCHMARK(BM_UdpDatagramEncode);

void BM_UdpDatagramDecode(benchmark::State& state) {
  const can::CanFrame f = can::make_frame(0x181, {1, 2, 3, 4, 5, 6, 7, 8});
  char buf[can::udp_wire::kMaxDatagramBytes];
  const std::size_t n = can::udp_wire::encode(f, 1.0, buf);
  can::udp_wire::Decoder d;
  can::CanFrame out;
  double t = 0;
  for (auto _ : state) benchmark::DoNotOptimize(d.decode(std::span<const char>(buf, n), out, t));
}
BENCHMARK(BM_UdpDatagramDecode);

void BM_CandumpFormat(benchmark::State& state) {
  const can::CanFrame f = can::make_frame(0x181, {1, 2, 3, 4, 5, 6, 7, 8});
  char buf[can::candump::kMaxLineBytes];
  for (auto _ : state) benchmark::DoNotOptimize(can::candump::format_line(f, "vcan0", 123456789, buf));
}
BENCHMARK(BM_CandumpFormat);

void BM_CandumpParse(benchmark::State& state) {
  can::candump::LogLine l;
  for (auto _ : state) benchmark::DoNotOptimize(can::candump::parse_line("(1436509052.249713) vcan0 181#0102030405060708", l));
}
BENCHMARK(BM_CandumpParse);

}  // namespace


