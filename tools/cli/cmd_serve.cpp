// platehand serve: the boot service. Loads and validates the configuration, brings the
// drivers up and the RT thread cycling, then accepts jobs over HTTP until it is told to
// stop. systemd: Type=notify (READY=1, STATUS=, STOPPING=1) and the watchdog, pinged only
// while the RT loop's heartbeat advances and no driver is faulted.
#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <sys/stat.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <regex>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "config/lab_config.hpp"
#include "tools/bringup/device_table.hpp"
#include "tools/service/lab_service.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/commands.hpp"
#include "tools/fleet/service_agv.hpp"

// Last: httplib pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include <httplib.h>

namespace platehand::tools {

const std::string& status_page_html();  // status_page.cpp, generated from status_page.html

namespace {

constexpr const char* kHelp =
    "usage: platehand serve [--config FILE] [--lab FILE] [--listen ADDR:PORT] [--token-file FILE]\n"
    "                       [--state-dir DIR] [--seed S] [--queue N]\n"
    "                       [--vda5050 BROKER_URL --vda5050-serial ID [--vda5050-manufacturer M] [--vda5050-interface I]]\n"
    "  The long-running controller: validates the configuration, configures and activates every driver,\n"
    "  starts the RT thread, then accepts jobs over HTTP (one at a time, a bounded queue) until SIGTERM or\n"
    "  SIGINT (the job under way reaches a safe state; exit 0). SIGHUP reloads the configuration between\n"
    "  jobs; an invalid file is rejected and the old one kept.\n"
    "  --listen: default 127.0.0.1:8080 (another address must be given here explicitly).\n"
    "  --state-dir: the custody journal and the API token; default $STATE_DIRECTORY (systemd's\n"
    "  StateDirectory=) or ./state.\n"
    "  --token-file: the bearer token for mutating calls (mode 0600); default STATE_DIR/api-token, created\n"
    "  with a random token when missing.\n"
    "  --queue: jobs waiting at most (default 4; 1..100). --seed: the simulated world's (default sim.seed).\n"
    "  --vda5050: also a VDA 5050 2.0 AGV on that MQTT broker (tcp://host:port; or robot.yaml fleet:, which\n"
    "  also holds TLS and credentials; each flag overrides its key): orders' picks and drops at\n"
    "  the lab's stations run as one-step jobs; topics uagv/v2/MANUFACTURER/ID/... (docs/fleet.md).\n"
    "  Tests only: --test-stall-rt-after S blocks R1's driver in read() S seconds after start;\n"
    "  --test-drop-r1-egm-after S makes R1's simulated EGM peer (drivers.r1: abb_egm, peer: sim) go silent then;\n"
    "  --test-marker-never-visible makes jobs end in SafeStop until a fault is acknowledged.\n"
    "  API: GET /api/v1/status, POST /api/v1/jobs, GET /api/v1/jobs/ID, POST /api/v1/jobs/ID/abort,\n"
    "  POST /api/v1/fault/ack, POST /api/v1/jobs/ID/resume, POST /api/v1/reset, POST /api/v1/custody/resolve,\n"
    "  GET /api/v1/events (SSE), GET /metrics, GET /.\n";

std::atomic<bool> g_journal_stream{false};
std::mutex g_log_mutex;

void log_line(app::LogLevel level, const std::string& line) {
  const std::lock_guard lock(g_log_mutex);
  if (g_journal_stream.load()) {
    // journald keeps the level from the syslog prefix.
    std::fprintf(stderr, "<%d>%s\n", static_cast<int>(level), line.c_str());
  } else {
    const char* tag = level == app::LogLevel::kError ? "error: " : level == app::LogLevel::kWarning ? "warning: " : "";
    std::fprintf(stderr, "platehand serve: %s%s\n", tag, line.c_str());
  }
  std::fflush(stderr);
}

void notify(const std::string& what) { (void)sd_notify(0, what.c_str()); }

std::string random_token() {
  unsigned char bytes[24];
  std::ifstream urandom("/dev/urandom", std::ios::binary);
  if (!urandom.read(reinterpret_cast<char*>(bytes), sizeof bytes)) throw std::runtime_error("cannot read /dev/urandom");
  std::string hex;
  char b[3];
  for (unsigned char c : bytes) {
    std::snprintf(b, sizeof b, "%02x", c);
    hex += b;
  }
  return hex;
}

std::string read_token(const std::filesystem::path& file, bool create) {
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0) {
    if (!create) throw InputError("--token-file " + file.string() + ": does not exist");
    const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0) throw InputError("--token-file " + file.string() + ": cannot create it");
    const std::string token = random_token() + "\n";
    const bool ok = ::write(fd, token.data(), token.size()) == static_cast<ssize_t>(token.size()) && ::fsync(fd) == 0;
    ::close(fd);
    if (!ok) throw InputError("--token-file " + file.string() + ": cannot write it");
    log_line(app::LogLevel::kInfo, "created an API token in " + file.string() + " (mode 0600)");
    return token.substr(0, token.size() - 1);
  }
  if ((st.st_mode & 077) != 0)
    throw InputError("--token-file " + file.string() + ": readable by others (mode " +
                     std::to_string((st.st_mode >> 6) & 7) + std::to_string((st.st_mode >> 3) & 7) +
                     std::to_string(st.st_mode & 7) + "); it must be 0600");
  std::ifstream in(file);
  std::string token;
  std::getline(in, token);
  while (!token.empty() && (token.back() == '\r' || token.back() == ' ')) token.pop_back();
  if (token.size() < 16) throw InputError("--token-file " + file.string() + ": holds no token of at least 16 characters");
  return token;
}

void answer(httplib::Response& res, const app::ApiAnswer& a) {
  res.status = a.status;
  res.set_content(a.body.dump(2) + "\n", "application/json");
}

}  // namespace

int cmd_serve(const Argv& argv) {
  if (wants_help(argv, kHelp)) return kExitOk;
  const Args args(argv, {"--test-marker-never-visible"},
                  {"--config", "--lab", "--listen", "--token-file", "--state-dir", "--seed", "--queue", "--test-stall-rt-after",
                   "--test-drop-r1-egm-after", "--vda5050", "--vda5050-serial", "--vda5050-manufacturer", "--vda5050-interface"});
  g_journal_stream.store(std::getenv("JOURNAL_STREAM") != nullptr);
  notify("STATUS=loading the configuration");

  // 1. Configuration (exit 3 naming file and key).
  const std::string robot_file = args.text("--config", ""), lab_file = args.text("--lab", "");
  config::RobotConfig robot = bringup::load_robot_config_checked(robot_file);
  config::LabConfig lab = lab_file.empty() ? config::default_lab_config() : config::load_lab_config(lab_file);
  for (const char* flag : {"--vda5050-serial", "--vda5050-manufacturer", "--vda5050-interface"})
    if (args.has(flag) && !args.has("--vda5050") && !robot.fleet.enabled())
      throw UsageError(std::string(flag) + " needs --vda5050 (or fleet.broker in robot.yaml)");
  check_protocol_custody(lab);
  const std::string listen = args.text("--listen", "127.0.0.1:8080");
  const auto [host, port] = parse_listen_address("--listen", listen);
  const char* state_env = std::getenv("STATE_DIRECTORY");
  const std::filesystem::path state_dir = args.text("--state-dir", state_env ? std::string(state_env) : std::string("state"));
  std::error_code ec;
  std::filesystem::create_directories(state_dir, ec);
  if (!std::filesystem::is_directory(state_dir)) throw UsageError("--state-dir " + state_dir.string() + ": cannot create it");
  const bool default_token = !args.has("--token-file");
  const std::string token =
      read_token(default_token ? state_dir / "api-token" : std::filesystem::path(args.text("--token-file", "")), default_token);

  // The fleet link, checked before any driver comes up.
  std::optional<fleet::ServiceAgvOptions> vda_options;
  if (args.has("--vda5050") || robot.fleet.enabled()) {
    // robot.yaml's fleet: block, each flag over its key.
    const config::FleetMembership& f = robot.fleet;
    fleet::ServiceAgvOptions vda;
    vda.link.broker_uri = args.text("--vda5050", f.broker);
    vda.identity.serial_number = args.text("--vda5050-serial", f.serial_number);
    vda.identity.manufacturer = args.text("--vda5050-manufacturer", f.manufacturer);
    vda.identity.interface_name = args.text("--vda5050-interface", f.interface_name);
    if (vda.identity.serial_number.empty())
      throw UsageError("--vda5050 needs --vda5050-serial (or fleet.serial_number in robot.yaml): this robot's serialNumber");
    vda.link.username = f.username;
    vda.link.ca_file = f.ca_file;
    vda.link.cert_file = f.cert_file;
    vda.link.key_file = f.key_file;
    vda.link.keepalive_s = f.keepalive_s;
    vda.state_interval_s = f.state_interval_s;
    if (!f.password_file.empty()) {
      std::ifstream in(f.password_file);
      if (!in || !std::getline(in, vda.link.password))
        throw InputError("fleet.password_file '" + f.password_file + "': cannot read a password from it");
    }
    vda_options = vda;
  }
  app::ServiceOptions options;
  options.state_dir = state_dir;
  options.queue_capacity = static_cast<std::size_t>(args.integer("--queue", 4, 1, 100));
  options.robot_file = robot_file;
  options.lab_file = lab_file;
  options.seed = args.seed("--seed", 1);
  app::ServiceTestFaults test_faults;
  test_faults.stall_rt_after_s = args.number("--test-stall-rt-after", -1.0, -1.0, 1e6);
  test_faults.drop_r1_egm_after_s = args.number("--test-drop-r1-egm-after", -1.0, -1.0, 1e6);
  test_faults.marker_never_visible = args.flag("--test-marker-never-visible");
  options.log = log_line;

  // Signals go to one thread (sigwait), never to the RT or HTTP threads.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  // 2.-3. Drivers configured and active, the RT thread cycling.
  notify("STATUS=bringing up the drivers");
  app::LabService service(robot, lab, options);
  service.set_test_faults(test_faults);
  std::unique_ptr<fleet::ServiceAgv> agv;
  if (vda_options) {
    try {
      agv = std::make_unique<fleet::ServiceAgv>(service, lab, *vda_options,
                                                [](const std::string& line) { log_line(app::LogLevel::kInfo, line); });
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--vda5050: ") + e.what());
    }
  }
  service.start();

  // 4. The API.
  httplib::Server server;
  auto authorized = [&](const httplib::Request& req, httplib::Response& res) {
    if (req.get_header_value("Authorization") == "Bearer " + token) return true;
    answer(res, {401, {{"error", {{"code", "unauthorized"}, {"message", "a valid 'Authorization: Bearer TOKEN' header is needed"}}}}});
    return false;
  };
  server.Get("/api/v1/status", [&](const httplib::Request&, httplib::Response& res) {
    nlohmann::json status = service.status();
    status["fleet"] = agv ? agv->status_json() : nlohmann::json(nullptr);
    answer(res, {200, status});
  });
  server.Post("/api/v1/jobs", [&](const httplib::Request& req, httplib::Response& res) {
    if (authorized(req, res)) answer(res, service.submit(req.body));
  });
  server.Get(R"(/api/v1/jobs/([A-Za-z0-9_-]+))", [&](const httplib::Request& req, httplib::Response& res) {
    answer(res, service.job(req.matches[1]));
  });
  server.Post(R"(/api/v1/jobs/([A-Za-z0-9_-]+)/abort)", [&](const httplib::Request& req, httplib::Response& res) {
    if (authorized(req, res)) answer(res, service.abort_job(req.matches[1]));
  });
  server.Post("/api/v1/fault/ack", [&](const httplib::Request& req, httplib::Response& res) {
    if (authorized(req, res)) answer(res, service.acknowledge_fault());
  });
  server.Post(R"(/api/v1/jobs/([A-Za-z0-9_-]+)/resume)", [&](const httplib::Request& req, httplib::Response& res) {
    if (authorized(req, res)) answer(res, service.resume_job(req.matches[1]));
  });
  server.Post("/api/v1/reset", [&](const httplib::Request& req, httplib::Response& res) {
    if (authorized(req, res)) answer(res, service.reset());
  });
  server.Post("/api/v1/custody/resolve", [&](const httplib::Request& req, httplib::Response& res) {
    if (authorized(req, res)) answer(res, service.resolve_custody(req.body));
  });
  server.Get("/metrics", [&](const httplib::Request&, httplib::Response& res) {
    res.set_content(service.metrics(), "text/plain; version=0.0.4; charset=utf-8");
  });
  server.Get("/", [&](const httplib::Request&, httplib::Response& res) {
    // The page carries the status at request time, so it renders before any fetch.
    auto embed = [](std::string json) {
      for (std::size_t p = 0; (p = json.find("</", p)) != std::string::npos; p += 3) json.replace(p, 2, "<\\/");
      return json;
    };
    std::string page = status_page_html();
    const std::string status_marker = "/*PLATEHAND_INITIAL_STATUS*/null", metrics_marker = "/*PLATEHAND_INITIAL_METRICS*/\"\"";
    if (const auto p = page.find(status_marker); p != std::string::npos)
      page.replace(p, status_marker.size(), embed(service.status().dump()));
    if (const auto p = page.find(metrics_marker); p != std::string::npos)
      page.replace(p, metrics_marker.size(), embed(nlohmann::json(service.metrics()).dump()));
    res.set_content(page, "text/html; charset=utf-8");
  });
  server.Get("/api/v1/events", [&](const httplib::Request&, httplib::Response& res) {
    auto sub = service.events().subscribe();
    {
      const std::lock_guard lock(sub->mutex);
      sub->queue.push_back("event: status\ndata: " + service.status().dump() + "\n\n");
    }
    res.set_header("Cache-Control", "no-cache");
    res.set_chunked_content_provider(
        "text/event-stream",
        [sub](std::size_t, httplib::DataSink& sink) {
          std::unique_lock lock(sub->mutex);
          sub->ready.wait_for(lock, std::chrono::seconds(1), [&] { return !sub->queue.empty() || sub->closed; });
          if (sub->closed && sub->queue.empty()) {
            sink.done();
            return true;
          }
          std::string out;
          while (!sub->queue.empty()) {
            out += sub->queue.front();
            sub->queue.pop_front();
          }
          lock.unlock();
          if (out.empty()) out = ": keep-alive\n\n";
          return sink.write(out.data(), out.size());
        },
        [&service, sub](bool) { service.events().unsubscribe(sub); });
  });
  // Every answer has a JSON body. A POST without Content-Length (nor chunked) would make
  // the server wait for a body until its read timeout: refuse it at once (411). A path
  // that exists under another method is 405, naming the methods it takes.
  static const std::vector<std::pair<std::string, std::regex>> kRoutes = {
      {"GET", std::regex("/api/v1/status")},           {"POST", std::regex("/api/v1/jobs")},
      {"GET", std::regex("/api/v1/jobs/[A-Za-z0-9_-]+")}, {"POST", std::regex("/api/v1/jobs/[A-Za-z0-9_-]+/(abort|resume)")},
      {"POST", std::regex("/api/v1/fault/ack")},       {"POST", std::regex("/api/v1/reset")},
      {"POST", std::regex("/api/v1/custody/resolve")}, {"GET", std::regex("/metrics")},
      {"GET", std::regex("/")},                        {"GET", std::regex("/api/v1/events")}};
  server.set_pre_routing_handler([](const httplib::Request& req, httplib::Response& res) {
    if (req.method == "POST" && !req.has_header("Content-Length") && req.get_header_value("Transfer-Encoding") != "chunked") {
      answer(res, {411, {{"error", {{"code", "length_required"},
                                    {"message", "a POST needs a Content-Length header (0 for no body) or a chunked body"}}}}});
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  server.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return;
    if (res.status == 404) {
      std::string allowed;
      for (const auto& [method, path] : kRoutes)
        if (std::regex_match(req.path, path) && allowed.find(method) == std::string::npos) allowed += (allowed.empty() ? "" : ", ") + method;
      if (!allowed.empty()) {
        res.set_header("Allow", allowed);
        answer(res, {405, {{"error", {{"code", "method_not_allowed"},
                                      {"message", req.method + " " + req.path + ": this path takes " + allowed}}}}});
        return;
      }
      answer(res, {404, {{"error", {{"code", "not_found"}, {"message", "no such path: " + req.path}}}}});
      return;
    }
    const int status = res.status;
    answer(res, {status, {{"error", {{"code", "http_" + std::to_string(status)}, {"message", "the request could not be served"}}}}});
  });
  server.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
    std::string what = "internal error";
    try {
      std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    answer(res, {500, {{"error", {{"code", "internal"}, {"message", what}}}}});
  });
  if (!server.bind_to_port(host, port)) {
    service.stop(0);
    throw UsageError("--listen " + listen + ": cannot bind (in use, or not an address of this machine)");
  }
  std::thread http([&] { server.listen_after_bind(); });

  // READY=1 once the drivers are active and the loop is cycling.
  const std::uint64_t beat0 = service.heartbeat();
  const auto ready_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (service.heartbeat() == beat0 && std::chrono::steady_clock::now() < ready_deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  if (service.heartbeat() == beat0) {
    server.stop();
    http.join();
    service.stop(0);
    throw std::runtime_error("the RT loop did not start cycling within 10 s");
  }
  log_line(app::LogLevel::kInfo, "ready: http://" + listen + "/ (state " + state_dir.string() + ")");
  if (agv) {
    agv->start();
    log_line(app::LogLevel::kInfo, "VDA 5050: " + args.text("--vda5050", "") + " as " + agv->status_json().value("state_topic", ""));
  }
  notify("READY=1\nSTATUS=" + service.status_line());

  // The watchdog: pinged at a quarter of WatchdogSec, only while the loop is alive.
  std::atomic<bool> quit{false};
  std::thread watchdog([&] {
    std::uint64_t usec = 0;
    const bool enabled = sd_watchdog_enabled(0, &usec) > 0 && usec > 0;
    const auto interval = enabled ? std::chrono::microseconds(usec / 4) : std::chrono::microseconds(500'000);
    std::uint64_t last_beat = service.heartbeat();
    std::string last_status;
    bool warned = false;
    while (!quit.load()) {
      std::this_thread::sleep_for(interval);
      const std::uint64_t beat = service.heartbeat();
      const bool alive = beat != last_beat && !service.driver_faulted();
      last_beat = beat;
      if (enabled && alive) notify("WATCHDOG=1");
      if (enabled && !alive && !warned && service.state() != app::ServiceState::kStopping) {
        log_line(app::LogLevel::kError, "watchdog: not pinging (the RT loop's heartbeat stopped or a driver is faulted)");
        warned = true;
      }
      if (alive) warned = false;
      const std::string s = service.status_line();
      if (s != last_status) {
        notify("STATUS=" + s);
        last_status = s;
      }
    }
  });

  int sig = 0;
  for (;;) {
    if (sigwait(&signals, &sig) != 0) continue;
    if (sig == SIGHUP) {
      log_line(app::LogLevel::kInfo, "SIGHUP: reloading the configuration between jobs");
      service.request_reload();
      continue;
    }
    break;
  }
  log_line(app::LogLevel::kInfo, std::string("stopping on ") + (sig == SIGINT ? "SIGINT" : "SIGTERM") +
                                     ": the job under way reaches a safe state");
  notify("STOPPING=1\nSTATUS=stopping");
  const auto t0 = std::chrono::steady_clock::now();
  if (agv) agv->stop();  // OFFLINE first: no order is taken while the service stops
  service.stop(sig);  // before the server: SSE streams end with it
  server.stop();
  http.join();
  quit.store(true);
  watchdog.join();
  log_line(app::LogLevel::kInfo, "stopped in " +
                                     std::to_string(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()) + " s");
  if (service.loop_stalled()) {
    std::fflush(nullptr);
    std::_Exit(kExitFailure);  // a stuck RT thread still holds the session
  }
  return kExitOk;
}

}  // namespace platehand::tools
