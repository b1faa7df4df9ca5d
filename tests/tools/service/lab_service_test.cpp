#include "tools/service/lab_service.hpp"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

#include <gtest/gtest.h>

#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "tools/service/prometheus_text.hpp"

namespace platehand::app {
namespace {

std::filesystem::path fresh_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("platehand-service-" + std::to_string(::getpid())) / name;
  std::filesystem::remove_all(dir);
  return dir;
}

std::string wait_for_end(LabService& service, const std::string& id) {
  for (int i = 0; i < 3000; ++i) {
    const std::string state = service.job(id).body.value("state", "");
    if (state != "queued" && state != "running") return state;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return "timeout";
}

// The service's API from several threads while jobs run and the configuration reloads:
// run under TSan in tools/test (label concurrency).
// A counter past 10^6 (17 min of 1 kHz cycles) keeps every digit: rate() over two scrapes
// needs them. (As a double at the stream's 6 significant digits it read 1.95475e+06.)
TEST(PrometheusText, CountersAndHistogramCountsAreWrittenAsIntegers) {
  std::ostringstream out;
  counter(out, "platehand_loop_cycles_total", "RT loop cycles run", 1'954'751);
  rt::LatencyHistogram h;
  for (int i = 0; i < 1'234'567; ++i) h.record(15'000);
  histogram_from(out, "platehand_loop_wakeup_latency_seconds", "wake-up", h);
  const std::string text = out.str();
  EXPECT_NE(text.find("platehand_loop_cycles_total 1954751\n"), std::string::npos) << text;
  EXPECT_NE(text.find("platehand_loop_wakeup_latency_seconds_count 1234567\n"), std::string::npos) << text;
  EXPECT_NE(text.find("platehand_loop_wakeup_latency_seconds_bucket{le=\"+Inf\"} 1234567\n"), std::string::npos) << text;
  EXPECT_EQ(text.find("e+"), std::string::npos) << text;
}

TEST(LabService, ApiCallsFromManyThreadsWhileJobsRunAndTheConfigReloads) {
  ServiceOptions options;
  options.state_dir = fresh_dir("concurrency");
  options.queue_capacity = 4;
  LabService service(config::default_robot_config(), config::default_lab_config(), options);
  service.start();
  std::atomic<bool> done{false};
  std::atomic<int> reads{0};
  std::vector<std::thread> readers;
  for (int t = 0; t < 3; ++t)
    readers.emplace_back([&] {
      while (!done.load()) {
        (void)service.status();
        (void)service.metrics();
        (void)service.heartbeat();
        (void)service.driver_faulted();
        (void)service.status_line();
        reads.fetch_add(1);
      }
    });
  auto events = service.events().subscribe();
  const ApiAnswer first = service.submit(
      R"({"protocol": [{"station": "storage", "action": "pick"}, {"station": "plate_sealer", "action": "place"}]})");
  ASSERT_EQ(first.status, 202) << first.body.dump();
  const ApiAnswer second = service.submit(
      R"({"protocol": [{"station": "plate_sealer", "action": "pick"}, {"station": "plate_sealer", "action": "place"}]})");
  ASSERT_EQ(second.status, 202) << second.body.dump();
  EXPECT_EQ(wait_for_end(service, first.body["id"]), "done") << service.job(first.body["id"]).body.dump();
  service.request_reload();
  EXPECT_EQ(wait_for_end(service, second.body["id"]), "done") << service.job(second.body["id"]).body.dump();
  const ApiAnswer bad = service.submit(R"({"protocol": [{"station": "nowhere", "action": "pick"}]})");
  EXPECT_EQ(bad.status, 400);
  EXPECT_EQ(bad.body["error"]["field"], "protocol[0].station");
  done.store(true);
  for (auto& r : readers) r.join();
  EXPECT_GT(reads.load(), 10);
  EXPECT_EQ(service.status()["custody"]["plate_at"], "plate_sealer");
  {
    const std::lock_guard lock(events->mutex);
    EXPECT_FALSE(events->queue.empty());
  }
  service.events().unsubscribe(events);
  service.stop(15);
  EXPECT_EQ(service.state(), ServiceState::kStopped);
}

// A reload (or restart) rebuilds the session and its simulated world: the new one must begin
// where custody says the plate is, not in the lab file's storage. The first fresh-clone
// failure of this came from a race: the reload landed before the next job started.
TEST(LabService, AfterAReloadTheSessionBeginsWhereCustodySaysThePlateIs) {
  ServiceOptions options;
  options.state_dir = fresh_dir("reload_custody");
  LabService service(config::default_robot_config(), config::default_lab_config(), options);
  service.start();
  const ApiAnswer first = service.submit(
      R"({"protocol": [{"station": "storage", "action": "pick"}, {"station": "plate_sealer", "action": "place"}]})");
  ASSERT_EQ(first.status, 202) << first.body.dump();
  ASSERT_EQ(wait_for_end(service, first.body["id"]), "done") << service.job(first.body["id"]).body.dump();
  // The controller takes a pending reload before a queued job: the job runs in the new session.
  service.request_reload();
  const ApiAnswer second = service.submit(
      R"({"protocol": [{"station": "plate_sealer", "action": "pick"}, {"station": "plate_sealer", "action": "place"}]})");
  ASSERT_EQ(second.status, 202) << second.body.dump();
  EXPECT_EQ(wait_for_end(service, second.body["id"]), "done") << service.job(second.body["id"]).body.dump();
  service.stop(15);
}

// The robot's action times as the service measures them: every finished visit updates the
// estimate (the built-in time counts as one sample), in the status and the metrics.
TEST(LabService, TheActionTimesAreMeasuredFromTheStepsItRuns) {
  ServiceOptions options;
  options.state_dir = fresh_dir("action_times");
  LabService service(config::default_robot_config(), config::default_lab_config(), options);
  service.start();
  const nlohmann::json before = service.status()["action_times"];
  ASSERT_EQ(before.value("visits", -1), 0) << before.dump();
  const double built_in_touch = before["seconds"]["touch"].get<double>();
  const ApiAnswer job = service.submit(
      R"({"protocol": [{"station": "storage", "action": "pick"}, {"station": "plate_sealer", "action": "place"}]})");
  ASSERT_EQ(job.status, 202) << job.body.dump();
  ASSERT_EQ(wait_for_end(service, job.body["id"]), "done") << service.job(job.body["id"]).body.dump();
  const nlohmann::json after = service.status()["action_times"];
  EXPECT_EQ(after.value("visits", -1), 2) << after.dump();
  const double touch = after["seconds"]["touch"].get<double>();
  EXPECT_TRUE(std::isfinite(touch) && touch > 0.0) << after.dump();
  EXPECT_NE(touch, built_in_touch) << "two touched visits moved the mean";
  EXPECT_NE(service.metrics().find("platehand_action_time_seconds{action=\"touch\"}"), std::string::npos);
  service.stop(15);
}

}  // namespace
}  // namespace platehand::app

