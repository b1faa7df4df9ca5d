// The HIL wires of ours: the instrument interface (its JSON codec, every refusal naming the
// field; the driver, a cpp-httplib client, against platehand hil's server over loopback, on
// the world's own instruments) and the wrist camera as MJPEG over HTTP (the stream driver,
// OpenCV's VideoCapture, against the simulated camera's server).
#include <algorithm>
#include <chrono>
#include <limits>
#include <thread>

#include <gtest/gtest.h>

#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "config/yaml_reader.hpp"
#include "drivers/hil_instrument/hil_instrument_driver.hpp"
#include "drivers/hil_instrument/hil_instrument_json.hpp"
#include "drivers/opencv_camera/camera_params.hpp"
#include "drivers/opencv_camera/frame_stamp.hpp"
#include "drivers/opencv_camera/stream_camera.hpp"
#include "drivers/sim/device_ends/instrument_server.hpp"
#include "drivers/sim/world/sim_params.hpp"
#include "drivers/sim/world/sim_world.hpp"
#include "drivers/sim/device_ends/mjpeg_server.hpp"
#include "rt/clock.hpp"

namespace platehand::drivers::hil_instrument {
namespace {

std::string why_refused(const std::string& body) {
  std::string why;
  EXPECT_FALSE(decode_status(body, why).has_value()) << body;
  return why;
}

TEST(HilInstrumentJson, PositionsAndFullSlotsCrossTheWire) {
  std::string why;
  EXPECT_EQ(decode_position(encode_position(11), why), 11);
  EXPECT_EQ(decode_position("{}", why), 0);  // a call without one: position 0
  EXPECT_EQ(decode_position("", why), 0);
  for (const char* bad : {R"({"position": -1})", R"({"position": 64})", R"({"position": 1.5})", R"({"position": "2"})", "[]", "{"}) {
    EXPECT_FALSE(decode_position(bad, why).has_value()) << bad;
    EXPECT_FALSE(why.empty()) << bad;
  }
  EXPECT_NE((decode_position(R"({"position": 64})", why), why).find("position"), std::string::npos) << why;
  hal::InstrumentStatus s;
  s.slots_full = 0x8000000000000005ull;
  const auto back = decode_status(encode_status(s, 0.0), why);
  ASSERT_TRUE(back.has_value()) << why;
  EXPECT_EQ(back->status.slots_full, 0x8000000000000005ull);
  EXPECT_NE(why_refused(R"({"state":"idle","busy":false,"busy_remaining_ms":0,"last_error":"none","slots_full":-1})").find("slots_full"),
            std::string::npos);
  const auto e = decode_call_answer(encode_call_answer(hal::InstrumentError::kNoSuchPosition), why);
  ASSERT_TRUE(e.has_value()) << why;
  EXPECT_EQ(*e, hal::InstrumentError::kNoSuchPosition);
}

TEST(HilInstrumentJson, StatusRoundTrips) {
  hal::InstrumentStatus s;
  s.state = hal::InstrumentState::kRunning;
  s.busy = true;
  s.last_error = hal::InstrumentError::kWrongState;
  std::string why;
  const auto back = decode_status(encode_status(s, 1500.0), why);
  ASSERT_TRUE(back.has_value()) << why;
  EXPECT_EQ(back->status.state, hal::InstrumentState::kRunning);
  EXPECT_TRUE(back->status.busy);
  EXPECT_EQ(back->status.last_error, hal::InstrumentError::kWrongState);
  EXPECT_DOUBLE_EQ(back->busy_remaining_ms, 1500.0);
  const auto answer = decode_call_answer(encode_call_answer(hal::InstrumentError::kNoLabware), why);
  ASSERT_TRUE(answer.has_value());
  EXPECT_EQ(*answer, hal::InstrumentError::kNoLabware);
}

TEST(HilInstrumentJson, EveryBadBodyIsRefusedNamingTheField) {
  EXPECT_NE(why_refused("<html>").find("not JSON"), std::string::npos);
  EXPECT_NE(why_refused("[1]").find("object"), std::string::npos);
  EXPECT_NE(why_refused(R"({"busy": false})").find("state"), std::string::npos);
  EXPECT_NE(why_refused(R"({"state": "dancing", "busy": false, "busy_remaining_ms": 0, "last_error": "none"})").find("dancing"),
            std::string::npos);
  EXPECT_NE(why_refused(R"({"state": "idle", "busy": 1, "busy_remaining_ms": 0, "last_error": "none"})").find("busy"),
            std::string::npos);
  EXPECT_NE(why_refused(R"({"state": "idle", "busy": false, "busy_remaining_ms": -5, "last_error": "none"})")
                .find("busy_remaining_ms"),
            std::string::npos);
  EXPECT_NE(why_refused(R"({"state": "idle", "busy": false, "busy_remaining_ms": 0, "last_error": "oops"})").find("last_error"),
            std::string::npos);
  std::string why;
  EXPECT_FALSE(decode_call_answer(R"({"error": 3})", why).has_value());
  EXPECT_NE(why.find("error"), std::string::npos);
}

TEST(HilInstrumentParams, RefusalsNameTheKey) {
  auto refusal = [](const char* yaml) -> std::string {
    try {
      (void)parse_hil_instrument_params(config::YamlReader::from_text(yaml, "t"));
    } catch (const config::ConfigError& e) {
      return e.what();
    }
    return "accepted";
  };
  EXPECT_EQ(refusal("{port: 8765}"), "accepted");
  EXPECT_NE(refusal("{port: 0}").find("port"), std::string::npos);
  EXPECT_NE(refusal("{host: ''}").find("host"), std::string::npos);
  EXPECT_NE(refusal("{request_timeout_ms: 5}").find("request_timeout_ms"), std::string::npos);
  EXPECT_NE(refusal("{hots: x}").find("hots"), std::string::npos);
}

struct HilWorldFixture : ::testing::Test {
  config::RobotConfig robot = config::default_robot_config();
  config::LabConfig lab = config::default_lab_config();
  rt::MonotonicClock clock;
  sim::SimWorld world{sim::parse_sim_params(robot), lab, 1, clock};
};

TEST_F(HilWorldFixture, TheDriverCallsTheWorldsInstrumentOverHttp) {
  sim::SimInstrumentServer server(world, {});
  HilInstrumentParams p;
  p.port = server.bound_port();
  std::vector<std::string> seen;
  server.set_call_observer([&](const std::string& i, const std::string& c) { seen.push_back(i + "." + c); });
  HilInstrumentDriver sealer(p, "plate_sealer", clock);
  ASSERT_EQ(sealer.configure(), hal::CallbackReturn::kSuccess) << sealer.last_error();
  ASSERT_EQ(sealer.activate(), hal::CallbackReturn::kSuccess);
  EXPECT_EQ(sealer.status().state, hal::InstrumentState::kIdle);
  EXPECT_EQ(sealer.prepare_for_input(0), hal::InstrumentError::kNone);
  EXPECT_EQ(sealer.status().state, hal::InstrumentState::kReadyForInput);
  // No plate was put in its nest: its sensor sees none, as a real sealer's would.
  EXPECT_EQ(sealer.labware_delivered(), hal::InstrumentError::kNoLabware);
  EXPECT_EQ(sealer.start_run(), hal::InstrumentError::kWrongState);
  ASSERT_EQ(seen.size(), 3u);
  EXPECT_EQ(seen[0], "plate_sealer.prepare_for_input");
  EXPECT_EQ(sealer.failed_requests(), 0u);
}

TEST_F(HilWorldFixture, AnInstrumentTheWorldLacksIsRefusedAtConfigureNamingIt) {
  sim::SimInstrumentServer server(world, {});
  HilInstrumentParams p;
  p.port = server.bound_port();
  HilInstrumentDriver nope(p, "centrifuge", clock);
  EXPECT_EQ(nope.configure(), hal::CallbackReturn::kFailure);
  EXPECT_NE(nope.last_error().find("centrifuge"), std::string::npos);
  EXPECT_NE(nope.last_error().find("plate_sealer"), std::string::npos);
}

TEST_F(HilWorldFixture, AServerGoneIsACommunicationErrorNotACrash) {
  HilInstrumentParams p;
  {
    sim::SimInstrumentServer server(world, {});
    p.port = server.bound_port();
  }
  p.request_timeout_ms = 200;
  HilInstrumentDriver sealer(p, "plate_sealer", clock);
  EXPECT_EQ(sealer.configure(), hal::CallbackReturn::kFailure);
  EXPECT_NE(sealer.last_error().find(std::to_string(p.port)), std::string::npos);
}

// One rule for every device: an idle instrument is polled when quiet for kIdlePollS, and
// kMaxFailedRequests failures in a row fault its link, naming it and the bound.
TEST_F(HilWorldFixture, AnIdleInstrumentWhoseServerDiedIsFaultedWithinItsBound) {
  rt::VirtualClock loop_clock(1);
  auto server = std::make_unique<sim::SimInstrumentServer>(world, sim::SimInstrumentServerParams{});
  HilInstrumentParams p;
  p.port = server->bound_port();
  p.request_timeout_ms = 200;
  HilInstrumentDriver sealer(p, "plate_sealer", loop_clock);
  ASSERT_EQ(sealer.configure(), hal::CallbackReturn::kSuccess) << sealer.last_error();
  ASSERT_EQ(sealer.activate(), hal::CallbackReturn::kSuccess);
  loop_clock.advance(1'100'000'000);
  EXPECT_TRUE(sealer.health().ok) << "an idle poll that is answered";
  server.reset();
  hal::LinkHealth h;
  int polls = 0;
  while (polls < 10 && (h = sealer.health()).ok) {
    loop_clock.advance(1'100'000'000);
    ++polls;
  }
  EXPECT_FALSE(h.ok);
  EXPECT_EQ(polls, HilInstrumentDriver::kMaxFailedRequests) << "faulted on the third failed idle poll";
  EXPECT_NE(std::string(h.cause_text()).find("plate_sealer link lost: 3 failed requests in a row"), std::string::npos)
      << h.cause_text();
}

TEST_F(HilWorldFixture, AStreamThatStopsSendingIsFaultedWithinItsBoundAndRecovers) {
  sim_camera::MjpegServerParams mp;
  mp.fps = 30.0;
  sim_camera::MjpegServer server(world, robot.vision.dictionary, 1, mp);
  opencv_camera::StreamCameraConfig c;
  c.url = "http://127.0.0.1:" + std::to_string(server.bound_port()) + mp.path;
  c.width = robot.vision.camera.width_px;
  c.height = robot.vision.camera.height_px;
  opencv_camera::StreamCamera camera(c);
  ASSERT_EQ(camera.configure(), hal::CallbackReturn::kSuccess) << camera.error();
  ASSERT_EQ(camera.activate(), hal::CallbackReturn::kSuccess);
  EXPECT_TRUE(camera.health().ok);
  // Frozen until lifted below. Frames sent before the freeze may still be arriving for a
  // while (CI, stop 37: on two loaded cores the reader drained queued frames for over 1.8 s),
  // so the bound is checked against the last arrival, not against the freeze.
  server.freeze_until(std::numeric_limits<std::int64_t>::max());
  const auto frozen_at = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(std::chrono::milliseconds(2000));
  hal::LinkHealth frozen = camera.health();
  while (frozen.ok && std::chrono::steady_clock::now() - frozen_at < std::chrono::seconds(20)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    frozen = camera.health();
  }
  EXPECT_FALSE(frozen.ok) << "no frame for over " << opencv_camera::StreamCamera::kSilentBoundS << " s";
  EXPECT_NE(std::string(frozen.cause_text()).find("sent no frame for"), std::string::npos) << frozen.cause_text();
  EXPECT_GE(frozen.silent_s, opencv_camera::StreamCamera::kSilentBoundS);
  EXPECT_LT(frozen.silent_s, opencv_camera::StreamCamera::kSilentBoundS + 1.0) << "faulted within its bound";
  server.freeze_until(0);
  hal::CameraFrame frame;
  ASSERT_EQ(camera.capture(frame, 4'000'000'000), hal::ReturnType::kOk);  // the stream is back
  EXPECT_TRUE(camera.health().ok);
  EXPECT_EQ(camera.deactivate(), hal::CallbackReturn::kSuccess);
}

TEST_F(HilWorldFixture, TheWristCameraStreamsAsMjpegWithFreshFramesOnly) {
  sim_camera::MjpegServerParams mp;
  mp.fps = 30.0;
  sim_camera::MjpegServer server(world, robot.vision.dictionary, 1, mp);
  opencv_camera::StreamCameraConfig c;
  c.url = "http://127.0.0.1:" + std::to_string(server.bound_port()) + mp.path;
  c.width = robot.vision.camera.width_px;
  c.height = robot.vision.camera.height_px;
  opencv_camera::StreamCamera camera(c);
  ASSERT_EQ(camera.configure(), hal::CallbackReturn::kSuccess) << camera.error();
  ASSERT_EQ(camera.activate(), hal::CallbackReturn::kSuccess);
  hal::CameraFrame frame;
  const std::int64_t asked = clock.now_ns();
  ASSERT_EQ(camera.capture(frame, 1'000'000'000), hal::ReturnType::kOk);
  EXPECT_GT(frame.header.stamp_ns, asked);  // arrived after the call, never a queued old one
  EXPECT_EQ(frame.width_px, c.width);
  EXPECT_EQ(frame.height_px, c.height);
  const std::uint64_t first = frame.header.sequence;
  ASSERT_EQ(camera.capture(frame, 1'000'000'000), hal::ReturnType::kOk);
  EXPECT_GT(frame.header.sequence, first);
  // A frozen camera sends nothing: capture times out, counted. Frames rendered before the
  // freeze may still arrive (decoding is slow under TSan, and a loaded machine queues more);
  // then nothing does.
  server.freeze_until(std::numeric_limits<std::int64_t>::max());
  int in_flight = 0;
  hal::ReturnType frozen = hal::ReturnType::kOk;
  while (in_flight <= 300 && (frozen = camera.capture(frame, 200'000'000)) == hal::ReturnType::kOk) ++in_flight;
  EXPECT_EQ(frozen, hal::ReturnType::kError) << in_flight << " frames arrived after the freeze";
  EXPECT_EQ(camera.capture_timeouts(), 1u);
  server.freeze_until(0);
  ASSERT_EQ(camera.capture(frame, 2'000'000'000), hal::ReturnType::kOk);  // and comes back
  EXPECT_EQ(camera.deactivate(), hal::CallbackReturn::kSuccess);
}

TEST_F(HilWorldFixture, AnEmbeddedCaptureTimeIsTheServersAndVisionNeverSeesItsStrip) {
  sim_camera::MjpegServerParams mp;
  mp.fps = 30.0;
  sim_camera::MjpegServer server(world, robot.vision.dictionary, 1, mp);
  opencv_camera::StreamCameraConfig c;
  c.url = "http://127.0.0.1:" + std::to_string(server.bound_port()) + mp.path;
  c.embedded_capture_time = true;
  opencv_camera::StreamCamera camera(c);
  ASSERT_EQ(camera.configure(), hal::CallbackReturn::kSuccess) << camera.error();
  ASSERT_EQ(camera.activate(), hal::CallbackReturn::kSuccess);
  for (int k = 0; k < 5; ++k) {
    hal::CameraFrame frame;
    const std::int64_t asked = clock.now_ns();
    ASSERT_EQ(camera.capture(frame, 1'000'000'000), hal::ReturnType::kOk);
    const std::int64_t returned = clock.now_ns();
    // The server's render time, before the frame arrived (its transfer is not zero, as an
    // arrival stamp's would be), and recent. The bound is loose: under ASan on two loaded
    // cores render, encode and decode took over 2 frame periods (fresh clone, stop 18).
    constexpr std::int64_t kRecentNs = 500'000'000;
    EXPECT_GT(frame.header.stamp_ns, asked - kRecentNs);
    EXPECT_LT(frame.header.stamp_ns, returned);
    EXPECT_GT(camera.last_transfer_ns(), 0);
    const int rows = opencv_camera::stamp_strip_rows(frame.width_px, frame.height_px);
    ASSERT_GT(rows, 0);
    const auto row = [&](int y) { return frame.pixels.subspan(static_cast<std::size_t>(y) * frame.stride_bytes, frame.width_px); };
    for (int y = 0; y < rows; ++y) ASSERT_TRUE(std::equal(row(y).begin(), row(y).end(), row(rows).begin())) << y;
  }
  EXPECT_EQ(camera.frames_without_stamp(), 0u);
  EXPECT_EQ(camera.deactivate(), hal::CallbackReturn::kSuccess);

  // A camera that writes no stamp is refused at bring-up, not silently stamped on arrival.
  sim_camera::MjpegServerParams plain = mp;
  plain.embed_capture_time = false;
  sim_camera::MjpegServer plain_server(world, robot.vision.dictionary, 1, plain);
  c.url = "http://127.0.0.1:" + std::to_string(plain_server.bound_port()) + mp.path;
  opencv_camera::StreamCamera unstamped(c);
  EXPECT_EQ(unstamped.configure(), hal::CallbackReturn::kFailure);
  EXPECT_NE(unstamped.error().find("no capture stamp"), std::string::npos) << unstamped.error();
}

TEST_F(HilWorldFixture, AStreamOfTheWrongSizeIsRefusedAtConfigure) {
  sim_camera::MjpegServer server(world, robot.vision.dictionary, 1, {});
  opencv_camera::StreamCameraConfig c;
  c.url = "http://127.0.0.1:" + std::to_string(server.bound_port()) + "/wrist.mjpg";
  c.width = 1280;
  c.height = 720;
  opencv_camera::StreamCamera camera(c);
  EXPECT_EQ(camera.configure(), hal::CallbackReturn::kFailure);
  EXPECT_NE(camera.error().find("1280x720"), std::string::npos);
}

TEST(StreamCameraParams, TheUrlIsRequiredAndMustBeHttp) {
  auto refusal = [](const char* yaml) -> std::string {
    try {
      (void)opencv_camera::parse_camera_params("stream", false, config::YamlReader::from_text(yaml, "t"));
    } catch (const config::ConfigError& e) {
      return e.what();
    }
    return "accepted";
  };
  EXPECT_EQ(refusal("{url: 'http://10.0.0.5/video.mjpg'}"), "accepted");
  EXPECT_NE(refusal("{}").find("url"), std::string::npos);
  EXPECT_NE(refusal("{url: '/dev/video0'}").find("url"), std::string::npos);
  EXPECT_NE(refusal("{url: 'http://x', reconnect_ms: 1}").find("reconnect_ms"), std::string::npos);
  EXPECT_EQ(refusal("{url: 'http://x', capture_time: embedded}"), "accepted");
  EXPECT_NE(refusal("{url: 'http://x', capture_time: exposure}").find("capture_time"), std::string::npos);
}

}  // namespace
}  // namespace platehand::drivers::hil_instrument
