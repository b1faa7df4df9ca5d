// platehand eval fleet-load: the master control's CPU under many robots' state. This process
// runs N simulated VDA 5050 robots (the real AGV endpoint and order handling, each action
// a scripted wait) on a broker, each publishing its state at --state-hz, and starts
// `platehand fleet` as their master in a process of its own with a batch that keeps it
// busy. The master's CPU time over the window (its /proc stat) against the window's length
// is its share of one core; the bound is 5 % for 20 robots at 1 Hz.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "config/lab_config.hpp"
#include "drivers/vda5050/agv_endpoint.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/commands.hpp"
#include "tools/cli/stop_signal.hpp"
#include "tools/fleet/scripted_agv.hpp"

extern char** environ;

namespace platehand::tools {

namespace {
namespace v = drivers::vda5050;

constexpr const char* kHelp =
    "usage: platehand eval fleet-load --broker URL [--robots N] [--seconds S] [--state-hz F] [--step-s T]\n"
    "                                 [--plates P] [--json]\n"
    "  N simulated VDA 5050 robots in this process (platehand's AGV endpoint and order handling; each\n"
    "  pick, drop or run a wait of T s), each publishing its state F times a second, and\n"
    "  `platehand fleet` as their master in its own process with P plates of the built-in lab's\n"
    "  protocol. After 3 s to settle, the master's CPU time over S s of wall time is its share of one\n"
    "  core. Defaults: --robots 20, --seconds 30, --state-hz 1, --step-s 5, --plates 12. Exit 0 when the\n"
    "  share is under 5 %, 1 when over (the figure is printed either way).\n"
    "  The broker is the caller's (a mosquitto on loopback will do); the robots' topics use the\n"
    "  manufacturer 'platehand-load'.\n";

double process_cpu_s(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(in, line)) return -1.0;
  const auto close = line.rfind(')');  // the name may hold spaces
  if (close == std::string::npos) return -1.0;
  std::istringstream rest(line.substr(close + 2));
  std::string field;
  long long utime = 0, stime = 0;
  for (int k = 3; k <= 15 && rest >> field; ++k) {
    if (k == 14) utime = std::stoll(field);
    if (k == 15) stime = std::stoll(field);
  }
  return static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

double own_cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

struct SimulatedRobot {
  std::unique_ptr<fleet::ScriptedActuator> actuator;
  std::unique_ptr<v::AgvEndpoint> endpoint;
};
}  // namespace

int cmd_eval_fleet_load(const Argv& argv) {
  if (wants_help(argv, kHelp)) return kExitOk;
  const Args args(argv, {"--json"}, {"--broker", "--robots", "--seconds", "--state-hz", "--step-s", "--plates"});
  const std::string broker = args.required_text("--broker");
  const int robots = static_cast<int>(args.integer("--robots", 20, 1, 200));
  const double seconds = args.number("--seconds", 30.0, 5.0, 3600.0);
  const double state_hz = args.number("--state-hz", 1.0, 1.0 / v::kStateIntervalMaxS, 20.0);
  const double step_s = args.number("--step-s", 5.0, 0.1, 600.0);
  const int plates = static_cast<int>(args.integer("--plates", 12, 1, 12));
  const bool json = args.flag("--json");
  const config::LabConfig lab = config::default_lab_config();
  constexpr const char* kManufacturer = "platehand-load";

  v::AgvCapabilities caps;
  for (const auto& st : lab.stations) caps.stations.push_back(st.name);
  std::vector<SimulatedRobot> fleet_robots(static_cast<std::size_t>(robots));
  std::string ids;
  try {
    for (int i = 0; i < robots; ++i) {
      SimulatedRobot& r = fleet_robots[static_cast<std::size_t>(i)];
      const std::string id = "load-r" + std::to_string(i + 1);
      ids += (i ? "," : "") + id;
      v::MqttLinkConfig link;
      link.broker_uri = broker;
      link.client_id = std::string(kManufacturer) + "-" + id;
      link.keepalive_s = 5.0;
      r.actuator = std::make_unique<fleet::ScriptedActuator>(step_s);
      // A simulated robot's own facts: it stands in the lab's map with a full battery.
      r.endpoint = std::make_unique<v::AgvEndpoint>(
          link, v::AgvIdentity{"uagv", kManufacturer, id}, caps, v::FactsheetInfo{}, *r.actuator,
          [] {
            v::AgvSnapshot s;
            s.position = v::AgvPosition{1.0, 0.5, 0.0, "map", true, std::nullopt, 0.05};
            s.battery = {100.0, false, std::nullopt};
            return s;
          },
          1.0 / state_hz);
      r.actuator->attach(r.endpoint.get());
    }
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--broker: ") + e.what());
  }
  const StopSignalScope stop;
  for (auto& r : fleet_robots) r.endpoint->start();

  // The master, in a process of its own.
  const std::filesystem::path out_file =
      std::filesystem::temp_directory_path() / ("platehand-fleet-load-" + std::to_string(getpid()) + ".json");
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  const std::vector<std::string> master_args = {self, "fleet", "--broker", broker, "--robots", ids, "--plates", std::to_string(plates),
                                                "--manufacturer", kManufacturer, "--timeout", std::to_string(static_cast<int>(seconds + 120)),
                                                "--json"};
  std::vector<char*> c_args;
  for (const auto& a : master_args) c_args.push_back(const_cast<char*>(a.c_str()));
  c_args.push_back(nullptr);
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, STDOUT_FILENO, out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  pid_t master = 0;
  const int spawned = posix_spawn(&master, self.c_str(), &files, nullptr, c_args.data(), environ);
  posix_spawn_file_actions_destroy(&files);
  if (spawned != 0) throw InputError("eval fleet-load: cannot start " + self + " fleet: " + std::strerror(spawned));

  auto published = [&] {
    std::uint64_t n = 0;
    for (const auto& r : fleet_robots) n += r.endpoint->health().link.published;
    return n;
  };
  auto alive = [&] {
    int status = 0;
    return waitpid(master, &status, WNOHANG) == 0;
  };
  std::this_thread::sleep_for(std::chrono::seconds(3));  // connect, subscribe, first orders
  const auto t0 = std::chrono::steady_clock::now();
  const double master0 = process_cpu_s(master), own0 = own_cpu_s();
  const std::uint64_t published0 = published();
  double master1 = master0, own1 = own0;
  std::uint64_t published1 = published0;
  bool master_ended = false;
  auto t1 = t0;
  while (StopSignalScope::received() == 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    if (!alive()) {
      master_ended = true;
      break;
    }
    master1 = process_cpu_s(master);
    own1 = own_cpu_s();
    published1 = published();
    t1 = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(t1 - t0).count() >= seconds) break;
  }
  if (!master_ended) {
    kill(master, SIGTERM);
    int status = 0;
    waitpid(master, &status, 0);
  }
  for (auto& r : fleet_robots) r.actuator->stop_running();
  for (auto& r : fleet_robots) r.actuator->join();
  for (auto& r : fleet_robots) r.endpoint->shutdown();
  nlohmann::json master_report = nullptr;
  {
    std::ifstream in(out_file);
    std::stringstream text;
    text << in.rdbuf();
    try {
      master_report = nlohmann::json::parse(text.str());
    } catch (const nlohmann::json::exception&) {
    }
  }
  std::filesystem::remove(out_file);
  if (StopSignalScope::received() != 0) return StopSignalScope::exit_code();

  const double window_s = std::chrono::duration<double>(t1 - t0).count();
  if (master_ended || master0 < 0 || window_s < 1.0)
    throw InputError("eval fleet-load: the master ended after " + std::to_string(window_s) + " s of the window (" +
                     (master_report.is_object() ? master_report.value("summary", nlohmann::json()).dump() : "no report") +
                     "): is the broker " + broker + " up? A longer --step-s keeps the batch going");
  const double share = (master1 - master0) / window_s;
  const double rate = static_cast<double>(published1 - published0) / window_s;
  nlohmann::json report = {{"robots", robots},
                           {"state_hz", state_hz},
                           {"window_s", window_s},
                           {"robot_messages_per_s", rate},
                           {"master_cpu_s", master1 - master0},
                           {"master_core_share", share},
                           {"bound", 0.05},
                           {"robots_core_share", (own1 - own0) / window_s},
                           {"master_summary", master_report.is_object() ? master_report["summary"] : nlohmann::json(nullptr)}};
  if (json) {
    std::cout << report.dump(2) << std::endl;
  } else {
    std::printf("eval fleet-load: %d robots at %.3g Hz, %.1f s: %.1f robot messages/s; the master used %.3f CPU s, %.2f %% of a core "
                "(bound 5 %%)%s; the robots (this process) %.1f %%\n",
                robots, state_hz, window_s, rate, master1 - master0, 100 * share, share < 0.05 ? "" : ": OVER THE BOUND",
                100 * (own1 - own0) / window_s);
  }
  return share < 0.05 ? kExitOk : kExitFailure;
}

}  // namespace platehand::tools
