// platehand fleet: a VDA 5050 master control for several robots sharing a lab. It takes a
// batch (as run --batch and experiment throughput do), splits each plate's workflow into
// transfers, sends each to a robot over the broker, and follows them to their end.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "config/batch_config.hpp"
#include "config/lab_config.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/commands.hpp"
#include "tools/cli/stop_signal.hpp"
#include "tools/fleet/fleet_link.hpp"

// Last: its <resolv.h> defines _res, a name Eigen's headers use.
#include <httplib.h>

namespace platehand::tools {

const std::string& fleet_page_html();  // fleet_page.cpp, generated from fleet_page.html

namespace {
constexpr const char* kHelp =
    "usage: platehand fleet --broker URL --robots ID[,ID...] (--batch FILE | --plates N) [--lab FILE]\n"
    "                       [--manufacturer NAME] [--interface NAME] [--timeout S] [--json]\n"
    "                       [--ca-file PEM] [--cert-file PEM --key-file PEM] [--username NAME --password-file FILE]\n"
    "                       [--listen ADDR:PORT [--linger S]]\n"
    "  A VDA 5050 2.0 master control. Each plate's workflow in the batch becomes one transfer per\n"
    "  hop (a pick at one station and a drop at the next), sent as an order to the free robot\n"
    "  that would finish it first; a station is reserved to one robot at a time. A robot whose\n"
    "  connection breaks or whose state stops for 65 s is taken out: its plate stays reported\n"
    "  as held by it, and the queue goes to the others.\n"
    "  --broker    tcp://host:port, or ssl://host:port (the broker's certificate is verified, its host name too)\n"
    "  --ca-file   ssl://: the CA that signed the broker's certificate (else the system's)\n"
    "  --cert-file, --key-file  ssl://: this master's own certificate and key, for a broker that asks for one\n"
    "  --username, --password-file  the broker's credentials (the file's first line is the password)\n"
    "  --robots    the robots' serialNumbers (topics uagv/v2/MANUFACTURER/ID/...)\n"
    "  --manufacturer  default platehand; --interface default uagv\n"
    "  --timeout   seconds to wait for every transfer to end (default 3600)\n"
    "  --listen    serve the fleet's status page (/) and API (GET /api/v1/status: robots, transfers with\n"
    "              their times, reservations, counts, the broker link, the last decisions) while it runs\n"
    "  --linger    keep serving S seconds after every transfer has ended (default 0)\n"
    "  A hop to a processor (pipetting, sealer, reader) ends with a run action there: the robot has\n"
    "  the instrument run on the plate and waits; the next hop starts once that run ended well.\n"
    "  Exit 0 every transfer done, 1 any failed or stranded or the timeout passed.\n";

std::vector<std::string> split_ids(const std::string& option, const std::string& text) {
  std::vector<std::string> out;
  if (!text.empty() && text.back() == ',') throw UsageError(option + ": an empty id in '" + text + "'");
  std::stringstream in(text);
  std::string id;
  while (std::getline(in, id, ',')) {
    if (id.empty()) throw UsageError(option + ": an empty id in '" + text + "'");
    out.push_back(id);
  }
  if (out.empty()) throw UsageError(option + ": name at least one robot");
  return out;
}
}  // namespace

int cmd_fleet(const Argv& argv) {
  if (wants_help(argv, kHelp)) return kExitOk;
  const Args args(argv, {"--json"},
                  {"--broker", "--robots", "--batch", "--plates", "--lab", "--manufacturer", "--interface", "--timeout", "--ca-file",
                   "--cert-file", "--key-file", "--username", "--password-file", "--listen", "--linger"});
  const bool json = args.flag("--json");
  if (args.has("--batch") == args.has("--plates")) throw UsageError("give one of --batch FILE and --plates N");
  const config::LabConfig lab = args.has("--lab") ? config::load_lab_config(args.text("--lab", "")) : config::default_lab_config();
  const config::BatchConfig batch = args.has("--batch") ? config::load_batch_config(args.text("--batch", ""), lab)
                                                        : config::protocol_batch_config(lab, static_cast<int>(args.integer("--plates", 1, 1, 64)));
  const double timeout_s = args.number("--timeout", 3600.0, 1.0, 7 * 24 * 3600.0);
  const double linger_s = args.number("--linger", 0.0, 0.0, 7 * 24 * 3600.0);
  if (args.has("--linger") && !args.has("--listen")) throw UsageError("--linger keeps the --listen page up: give --listen too");
  ListenAddress listen;  // port 0: no page
  if (args.has("--listen")) listen = parse_listen_address("--listen", args.text("--listen", ""));
  fleet::FleetLinkOptions options;
  options.link.broker_uri = args.required_text("--broker");
  options.manufacturer = args.text("--manufacturer", "platehand");
  options.interface_name = args.text("--interface", "uagv");
  options.link.ca_file = args.text("--ca-file", "");
  options.link.cert_file = args.text("--cert-file", "");
  options.link.key_file = args.text("--key-file", "");
  for (const auto& [flag, file] : {std::pair{"--ca-file", &options.link.ca_file}, {"--cert-file", &options.link.cert_file},
                                   {"--key-file", &options.link.key_file}}) {
    if (file->empty()) continue;
    if (options.link.broker_uri.rfind("ssl://", 0) != 0) throw UsageError(std::string(flag) + " needs an ssl:// --broker");
    if (!std::filesystem::is_regular_file(*file)) throw UsageError(std::string(flag) + " '" + *file + "' is not a file");
  }
  if (options.link.cert_file.empty() != options.link.key_file.empty()) throw UsageError("--cert-file and --key-file go together");
  options.link.username = args.text("--username", "");
  if (args.has("--password-file")) {
    if (!args.has("--username")) throw UsageError("--password-file needs --username");
    const std::string file = args.text("--password-file", "");
    std::ifstream in(file);
    if (!in || !std::getline(in, options.link.password) || options.link.password.empty())
      throw UsageError("--password-file '" + file + "': cannot read a password from its first line");
  }
  std::unique_ptr<fleet::FleetLink> link;
  std::vector<fsm::fleet::TransferRequest> transfers;
  try {
    fsm::fleet::FleetConfig fc = fleet::fleet_config(lab, batch, split_ids("--robots", args.required_text("--robots")));
    transfers = fleet::transfers_of(lab, batch);
    link = std::make_unique<fleet::FleetLink>(options, fc, [json](const std::string& line) {
      if (!json) std::printf("fleet: %s\n", line.c_str());
      std::fflush(stdout);
    });
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  // The page and API: read-only, from the link's thread-safe status.
  httplib::Server server;
  std::thread http;
  if (listen.port > 0) {
    server.Get("/api/v1/status", [&](const httplib::Request&, httplib::Response& res) {
      res.set_content(link->status_json().dump(), "application/json");
    });
    server.Get("/", [](const httplib::Request&, httplib::Response& res) { res.set_content(fleet_page_html(), "text/html; charset=utf-8"); });
    if (!server.bind_to_port(listen.host, listen.port))
      throw UsageError("--listen " + listen.host + ":" + std::to_string(listen.port) + ": cannot bind (in use, or not an address of this machine)");
    http = std::thread([&] { server.listen_after_bind(); });
    if (!json) std::printf("fleet: status page http://%s:%d/\n", listen.host.c_str(), listen.port);
  }
  struct HttpStop {
    httplib::Server& server;
    std::thread& thread;
    ~HttpStop() {
      server.stop();
      if (thread.joinable()) thread.join();
    }
  } http_stop{server, http};
  const StopSignalScope stop;
  link->start();
  link->request(transfers);
  const auto began = std::chrono::steady_clock::now();
  bool ended = false;
  auto next_link_note = began + std::chrono::seconds(5);
  while (StopSignalScope::received() == 0) {
    if ((ended = link->wait_until_ended(0.5))) break;
    const auto now = std::chrono::steady_clock::now();
    if (now - began > std::chrono::duration<double>(timeout_s)) break;
    if (now >= next_link_note) {
      next_link_note = now + std::chrono::seconds(10);
      if (const auto h = link->link_health(); !h.connected && !json)
        std::printf("fleet: not connected to %s: %s\n", options.link.broker_uri.c_str(), h.last_error.c_str());
    }
  }
  // A signal while the page lingers only ends the lingering: the transfers' outcome stands.
  const int stopped_by = StopSignalScope::received();
  if (ended && linger_s > 0.0 && stopped_by == 0) {
    if (!json) std::printf("fleet: every transfer has ended; the page stays up %.0f s\n", linger_s);
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(linger_s);
    while (StopSignalScope::received() == 0 && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  const auto state = link->state();
  link->stop();
  int done = 0, failed = 0, stranded = 0, open = 0;
  for (const auto& t : state.transfers) {
    if (t.phase == fsm::fleet::TransferPhase::kDone) ++done;
    else if (t.phase == fsm::fleet::TransferPhase::kFailed) ++failed;
    else if (t.phase == fsm::fleet::TransferPhase::kStranded) ++stranded;
    else ++open;
  }
  const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
  nlohmann::json out = fleet::fleet_json(state);
  out["summary"] = {{"transfers", state.transfers.size()}, {"done", done}, {"failed", failed}, {"stranded", stranded},
                    {"open", open}, {"elapsed_s", elapsed_s}, {"malformed_messages", link->messages_malformed()},
                    {"stopped_by_signal", stopped_by},
                    {"broker_connects", link->link_health().connects}, {"broker_connection_losses", link->link_health().connection_losses}};
  if (json) {
    std::printf("%s\n", out.dump(2).c_str());
  } else {
    for (const auto& t : state.transfers)
      std::printf("  %-12s %-8s %-12s -> %-12s %-9s %-6s %s\n", t.request.id.c_str(), t.request.plate.c_str(), t.request.from.c_str(),
                  t.request.to.c_str(), fsm::fleet::to_string(t.phase), t.robot.c_str(), t.detail.c_str());
    std::printf("fleet: %d of %zu transfers done, %d failed, %d stranded, %d open, in %.1f s\n", done, state.transfers.size(), failed,
                stranded, open, elapsed_s);
  }
  if (stopped_by != 0) return StopSignalScope::exit_code();
  return ended && failed == 0 && stranded == 0 ? kExitOk : kExitFailure;
}

}  // namespace platehand::tools
