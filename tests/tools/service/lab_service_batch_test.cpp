// Batch jobs in the service: a batch run whole, and one stopped part way and resumed
// from the custody journal after a restart (label service: TSan runs lab_service_test).
#include "tools/service/lab_service.hpp"

#include <unistd.h>

#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "config/lab_config.hpp"
#include "config/robot_config.hpp"

namespace platehand::app {
namespace {

std::filesystem::path fresh_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("platehand-service-batch-" + std::to_string(::getpid())) / name;
  std::filesystem::remove_all(dir);
  return dir;
}

std::string wait_for_end(LabService& service, const std::string& id) {
  for (int i = 0; i < 6000; ++i) {
    const std::string state = service.job(id).body.value("state", "");
    if (state != "queued" && state != "running") return state;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return "timeout";
}

}  // namespace
}  // namespace platehand::app

namespace platehand::app {
namespace {

// A batch job: two plates through the CMC protocol at once, each plate's custody
// journalled, the status showing every plate's place and the robot's queue.
TEST(LabServiceBatch, ABatchJobRunsEveryPlateAndJournalsEachOnesCustody) {
  ServiceOptions options;
  options.state_dir = fresh_dir("batch");
  LabService service(config::default_robot_config(), config::default_lab_config(), options);
  service.start();
  EXPECT_EQ(service.submit(R"({"batch": 2, "runs": 2})").status, 400);
  const ApiAnswer bad = service.submit(R"({"batch": {"plates": [{"id": "A", "workflow": ["storage", "oven"]}]}})");
  EXPECT_EQ(bad.status, 400);
  EXPECT_EQ(bad.body["error"]["field"], "batch.plates[0].workflow[1]") << bad.body.dump();
  EXPECT_EQ(service.submit(R"({"batch": 2, "schedule": "fastest"})").body["error"]["field"], "schedule");
  const ApiAnswer job = service.submit(R"({"batch": 2})");
  ASSERT_EQ(job.status, 202) << job.body.dump();
  bool saw_queue = false;
  for (int i = 0; i < 3000; ++i) {
    const nlohmann::json st = service.status();
    if (st["batch"].is_object() && st["batch"]["state"] == "running" && st["batch"]["robot_queue"].size() >= 2) saw_queue = true;
    const std::string state = service.job(job.body["id"]).body.value("state", "");
    if (state != "queued" && state != "running") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const nlohmann::json done = service.job(job.body["id"]).body;
  ASSERT_EQ(done["state"], "done") << done.dump();
  EXPECT_TRUE(saw_queue);
  ASSERT_EQ(done["plates"].size(), 2u);
  for (const auto& p : done["plates"]) {
    EXPECT_TRUE(p["done"].get<bool>()) << p.dump();
    EXPECT_EQ(p["at"].get<std::string>().rfind("discard[", 0), 0u) << p.dump();
  }
  int placed = 0;
  for (const auto& s : done["batch_steps"])
    if (s["action"] == "place") {
      ++placed;
      EXPECT_EQ(s["score"], 1.0) << s.dump();
    }
  EXPECT_EQ(placed, 8);
  EXPECT_GT(done["plates_per_hour"].get<double>(), 0.0);
  const nlohmann::json status = service.status();
  EXPECT_EQ(status["batch"]["job"], job.body["id"]);
  EXPECT_TRUE(status["batch"]["robot_queue"].empty()) << status["batch"].dump();
  service.stop(15);
  // The journal, read afresh, has each plate where the service left it.
  CustodyJournal journal(options.state_dir / "custody.journal");
  ASSERT_EQ(journal.state().plates.size(), 2u);
  EXPECT_EQ(journal.state().plates.at("P001").at, "discard[0]");
  EXPECT_EQ(journal.state().plates.at("P002").at, "discard[1]");
}

// Stopped part way (SIGTERM: the motion under way ends, R2 keeps its plate) and started
// again on the same state dir: the interrupted batch resumes from where the journal has
// every plate, R2's first, and every plate finishes its workflow.
TEST(LabServiceBatch, ABatchInterruptedByAStopResumesFromTheJournalAfterARestart) {
  ServiceOptions options;
  options.state_dir = fresh_dir("batch_resume");
  std::string id;
  {
    LabService service(config::default_robot_config(), config::default_lab_config(), options);
    service.start();
    const ApiAnswer job = service.submit(R"({"batch": 3})");
    ASSERT_EQ(job.status, 202) << job.body.dump();
    id = job.body["id"];
    // Stopped while R2 carries the first plate from the pipetting station (its second pick).
    bool carrying = false;
    for (int i = 0; i < 6000 && !carrying; ++i) {
      const nlohmann::json j = service.job(id).body;
      carrying = j.contains("batch_steps") && j["batch_steps"].size() >= 4 && j["batch_steps"].back()["action"] == "pick";
      if (!carrying) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    ASSERT_TRUE(carrying);
    service.stop(15);
    EXPECT_EQ(service.job(id).body["state"], "interrupted");
  }
  {
    CustodyJournal journal(options.state_dir / "custody.journal");
    EXPECT_EQ(journal.state().plates.at("P001").at, "R2");  // kept, not dropped
  }
  LabService service(config::default_robot_config(), config::default_lab_config(), options);
  service.start();
  const nlohmann::json before = service.job(id).body;
  EXPECT_EQ(before["state"], "interrupted") << before.dump();
  int placed_before = 0, done_before = 0;
  for (const auto& p : before["plates"]) done_before += p["done"].get<bool>() ? 1 : 0;
  for (const auto& s : before["batch_steps"]) placed_before += s["action"] == "place" && s["ok"].get<bool>() ? 1 : 0;
  EXPECT_GT(placed_before, 0) << before.dump();
  const ApiAnswer other = service.submit(R"({"batch": 1})");  // R2 still holds P001, by the journal
  EXPECT_EQ(other.status, 409) << other.body.dump();
  EXPECT_NE(other.body.dump().find("R2 holds plate P001"), std::string::npos) << other.body.dump();
  const ApiAnswer resumed = service.resume_job(id);
  ASSERT_EQ(resumed.status, 202) << resumed.body.dump();
  EXPECT_EQ(wait_for_end(service, resumed.body["id"]), "done") << service.job(resumed.body["id"]).body.dump();
  const nlohmann::json after = service.job(resumed.body["id"]).body;
  int placed_after = 0;
  for (const auto& s : after["batch_steps"]) {
    if (s["action"] != "place") continue;
    ++placed_after;
    EXPECT_EQ(s["score"], 1.0) << s.dump();
  }
  // Every placement of the 3 plates' workflows happened once, before or after the stop.
  EXPECT_EQ(placed_before + placed_after, 12) << before["batch_steps"].dump() << "\n" << after["batch_steps"].dump();
  for (const auto& p : after["plates"]) EXPECT_TRUE(p["done"].get<bool>()) << p.dump();
  EXPECT_EQ(service.resume_job(resumed.body["id"]).status, 409);  // done: nothing to resume
  service.stop(15);
}

}  // namespace
}  // namespace platehand::app
