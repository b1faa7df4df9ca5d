// platehand ctl: the client of `platehand serve`'s API.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "tools/cli/args.hpp"
#include "tools/cli/commands.hpp"

namespace platehand::tools {
namespace {

constexpr const char* kHelp =
    "usage: platehand ctl [--url URL] [--token-file FILE] [--json] <command>\n"
    "  status                      the service's state, drivers, loop, current job and custody\n"
    "  submit [--protocol cmc|STEPS] [--runs N] [--strategy VL|CV|CV+TF] [--wait]\n"
    "  submit --plates N [--schedule dispatch|sequential] [--strategy ...] [--wait]\n"
    "                              STEPS is station:action,... (for example storage:pick,plate_sealer:place);\n"
    "                              --plates N: a batch of N plates on the lab's protocol, scheduled;\n"
    "                              --wait follows the job to its end (exit 0 done, 1 otherwise)\n"
    "  job ID                      one job's steps, outcomes and times (as run --json)\n"
    "  watch [--job ID]            the event stream; with --job, until that job ends\n"
    "  abort ID                    stop a job (the motion under way ends, R1 parks, R2 keeps the plate)\n"
    "  ack                         acknowledge a fault\n"
    "  resume ID                   after an ack: queue what a failed or interrupted job left undone\n"
    "  reset                       after an ack: bring every driver down and up again\n"
    "  resolve --plate-at WHERE    tell the service where the plate is (an instrument, R2 or none)\n"
    "  Defaults: --url http://127.0.0.1:8080, --token-file $STATE_DIRECTORY/api-token or state/api-token,\n"
    "  --protocol cmc, --runs 1, --strategy CV+TF.\n"
    "  Exit: 0 done; 1 the service refused or the job did not complete; 2 bad arguments; 3 no service.\n";

struct Target {
  std::string url = "http://127.0.0.1:8080";
  std::string token;
};

std::string token_from(const std::string& file) {
  std::ifstream in(file);
  std::string t;
  std::getline(in, t);
  return t;
}

httplib::Headers headers(const Target& t) {
  httplib::Headers h;
  if (!t.token.empty()) h.emplace("Authorization", "Bearer " + t.token);
  return h;
}

[[noreturn]] void no_service(const Target& t, const httplib::Error e) {
  throw InputError("--url " + t.url + ": no answer (" + httplib::to_string(e) + "); is `platehand serve` running?");
}

std::string text_of(const nlohmann::json& j, const char* key) {
  return j.is_object() && j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : std::string();
}

// One step as a line: where, what, its outcome, score and time, and why it failed.
std::string step_line(const nlohmann::json& st) {
  char head[160];
  std::snprintf(head, sizeof head, "%-18s %-6s %-19s", text_of(st, "station").c_str(), text_of(st, "action").c_str(),
                text_of(st, "outcome").c_str());
  std::string line = head;
  if (st.contains("score") && st["score"].is_number()) {
    char score[40];
    std::snprintf(score, sizeof score, " score %.1f", st["score"].get<double>());
    line += score;
  }
  if (st.contains("duration_s") && st["duration_s"].is_number()) {
    char t[40];
    std::snprintf(t, sizeof t, "  %.1f s", st["duration_s"].get<double>());
    line += t;
  }
  if (!text_of(st, "error").empty()) line += "  [" + text_of(st, "error") + "]";
  return line;
}

// A job as its service record tells it: state, every run's steps, the failure's cause.
void print_job(const nlohmann::json& job) {
  std::printf("%s %s", text_of(job, "id").c_str(), text_of(job, "state").c_str());
  if (!text_of(job, "failure").empty()) std::printf(": %s", text_of(job, "failure").c_str());
  std::printf("\n");
  if (!job.contains("runs") || !job["runs"].is_array()) return;
  int run = 0;
  for (const auto& r : job["runs"]) {
    ++run;
    if (!r.contains("steps") || !r["steps"].is_array()) continue;
    for (const auto& st : r["steps"]) std::printf("  run %d  %s\n", run, step_line(st).c_str());
  }
}

// An event of the stream as a readable line.
std::string event_line(const std::string& type, const nlohmann::json& d) {
  if (!d.is_object()) return type;
  if (type == "progress")
    return text_of(d, "job") + " run " + std::to_string(d.value("run", 0)) + "  " + text_of(d, "station") + " " +
           text_of(d, "action") + ": " + text_of(d, "state");
  if (type == "step" && d.contains("step"))
    return text_of(d, "job") + " run " + std::to_string(d.value("run", 0)) + "  " + step_line(d["step"]);
  if (type == "job") {
    std::string line = text_of(d, "id") + " " + text_of(d, "state");
    if (!text_of(d, "failure").empty()) line += ": " + text_of(d, "failure");
    if (!text_of(d, "resumes").empty()) line += " (resumes " + text_of(d, "resumes") + ")";
    return line;
  }
  if (type == "state") return "service " + text_of(d, "state");
  if (type == "custody") {
    std::string line = "plate at " + text_of(d, "plate_at");
    if (!text_of(d, "mismatch").empty()) line += "; custody and R2's gripper disagree: " + text_of(d, "mismatch");
    return line;
  }
  if (type == "fault")
    return d.value("acknowledged", false) ? std::string("fault acknowledged") : "fault: " + text_of(d, "cause");
  if (type == "reload") return d.value("ok", false) ? std::string("configuration reloaded") : "reload refused: " + text_of(d, "error");
  if (type == "reset") return "drivers reset";
  return d.dump();
}

int print_answer(const httplib::Result& r, bool json, const char* what) {
  nlohmann::json body = nlohmann::json::parse(r->body, nullptr, false);
  if (json) {
    std::printf("%s\n", body.is_discarded() ? r->body.c_str() : body.dump(2).c_str());
  } else if (r->status >= 400) {
    // The server's own words, and the field it named.
    std::string message = r->body.empty() ? std::string("(no body)") : r->body;
    if (body.is_object() && body.contains("error") && body["error"].is_object()) {
      message = body["error"].value("message", message);
      if (!text_of(body["error"], "field").empty()) message += " (" + text_of(body["error"], "field") + ")";
    }
    std::fprintf(stderr, "platehand ctl %s: %d %s\n", what, r->status, message.c_str());
  } else if (body.is_object() && body.contains("runs")) {
    print_job(body);
  } else if (body.is_object() && body.contains("id") && body.contains("state")) {
    std::printf("%s %s\n", text_of(body, "id").c_str(), text_of(body, "state").c_str());
  } else {
    std::printf("%s\n", body.is_discarded() ? r->body.c_str() : body.dump(2).c_str());
  }
  return r->status < 300 ? kExitOk : kExitFailure;
}

}  // namespace

int cmd_ctl(const Argv& argv) {
  if (argv.empty()) throw UsageError(std::string("ctl needs a command\n") + kHelp);
  if (wants_help(argv, kHelp)) return kExitOk;
  // `ctl [global options] <command> [its args]`, options in any place: a value option takes
  // the next word; the first other word is the command, the second its argument (an ID).
  static const std::vector<std::string> kValueOptions = {"--url", "--token-file", "--protocol", "--runs",
                                                         "--strategy", "--job", "--plate-at", "--plates", "--schedule"};
  std::string command, positional;
  Argv options;
  for (std::size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (a.rfind("--", 0) == 0) {
      options.push_back(a);
      if (std::find(kValueOptions.begin(), kValueOptions.end(), a) != kValueOptions.end() && i + 1 < argv.size())
        options.push_back(argv[++i]);
    } else if (command.empty()) {
      command = a;
    } else if (positional.empty()) {
      positional = a;
    } else {
      throw UsageError("ctl " + command + ": unexpected argument '" + a + "'\n" + kHelp);
    }
  }
  if (command.empty()) throw UsageError(std::string("ctl needs a command\n") + kHelp);
  const Args args(options, {"--json", "--wait"},
                  {"--url", "--token-file", "--protocol", "--runs", "--strategy", "--job", "--plate-at", "--plates", "--schedule"});
  Target t;
  t.url = args.text("--url", t.url);
  const char* state_env = std::getenv("STATE_DIRECTORY");
  const std::string token_file =
      args.text("--token-file", (state_env ? std::string(state_env) : std::string("state")) + "/api-token");
  t.token = token_from(token_file);
  const bool json = args.flag("--json");
  httplib::Client client(t.url);
  if (!client.is_valid()) throw UsageError("--url must be http://HOST:PORT, got '" + t.url + "'");
  client.set_connection_timeout(3, 0);
  client.set_read_timeout(30, 0);

  auto need_token = [&] {
    if (t.token.empty()) throw InputError("--token-file " + token_file + ": no token (the service writes one into its state dir)");
  };
  if (command == "status") {
    const auto r = client.Get("/api/v1/status");
    if (!r) no_service(t, r.error());
    if (json) return print_answer(r, true, "status");
    const nlohmann::json s = nlohmann::json::parse(r->body);
    std::printf("state %s", s["state"].get<std::string>().c_str());
    if (!s["job"].is_null())
      std::printf(", %s run %d at %s (%s %s)", s["job"]["id"].get<std::string>().c_str(), s["job"]["run"].get<int>(),
                  s["job"]["station"].get<std::string>().c_str(), s["job"]["action"].get<std::string>().c_str(),
                  s["job"]["state"].get<std::string>().c_str());
    std::printf("\nplate: %s", s["custody"]["plate_at"].get<std::string>().c_str());
    if (!s["custody"]["interrupted_job"].is_null())
      std::printf(" (job %s was interrupted)", s["custody"]["interrupted_job"].get<std::string>().c_str());
    if (s["custody"].contains("gripper_mismatch") && !s["custody"]["gripper_mismatch"].is_null())
      std::printf("\ncustody and R2's gripper disagree, nothing moves: %s",
                  s["custody"]["gripper_mismatch"].get<std::string>().c_str());
    std::printf("\nloop: %s clock, %llu cycles, wake-up p99 %.0f us, missed %llu\n", s["loop"]["clock"].get<std::string>().c_str(),
                static_cast<unsigned long long>(s["loop"]["cycles"].get<std::uint64_t>()), s["loop"]["wakeup_p99_us"].get<double>(),
                static_cast<unsigned long long>(s["loop"]["missed_cycles"].get<std::uint64_t>()));
    if (!s["fault"].is_null()) std::printf("fault: %s\n", s["fault"]["cause"].get<std::string>().c_str());
    return kExitOk;
  }
  if (command == "submit") {
    need_token();
    nlohmann::json body = {{"strategy", args.text("--strategy", "CV+TF")}};
    const std::string protocol = args.text("--protocol", "cmc");
    if (args.has("--plates")) {
      if (args.has("--protocol") || args.has("--runs")) throw UsageError("--plates: a batch runs the lab's protocol once per plate");
      body["batch"] = args.integer("--plates", 1, 1, 64);
      if (args.has("--schedule")) body["schedule"] = args.text("--schedule", "dispatch");
    } else if (args.has("--schedule")) {
      throw UsageError("--schedule: only with --plates");
    } else if (protocol == "cmc") {
      body["runs"] = args.integer("--runs", 1, 1, 100);
      body["protocol"] = "cmc";
    } else {
      nlohmann::json steps = nlohmann::json::array();
      std::size_t pos = 0;
      while (pos <= protocol.size()) {
        const std::size_t comma = protocol.find(',', pos);
        const std::string item = protocol.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
        const auto colon = item.find(':');
        if (colon == std::string::npos) throw UsageError("--protocol: each step is station:action, got '" + item + "'");
        steps.push_back({{"station", item.substr(0, colon)}, {"action", item.substr(colon + 1)}});
        if (comma == std::string::npos) break;
        pos = comma + 1;
      }
      body["protocol"] = steps;
      body["runs"] = args.integer("--runs", 1, 1, 100);
    }
    const auto r = client.Post("/api/v1/jobs", headers(t), body.dump(), "application/json");
    if (!r) no_service(t, r.error());
    if (!args.flag("--wait") || r->status != 202) return print_answer(r, json, "submit");
    const std::string id = nlohmann::json::parse(r->body)["id"];
    if (!json) std::fprintf(stderr, "submitted %s; waiting\n", id.c_str());
    for (;;) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      const auto j = client.Get("/api/v1/jobs/" + id);
      if (!j) no_service(t, j.error());
      const nlohmann::json job = nlohmann::json::parse(j->body);
      const std::string state = job.value("state", "");
      if (state == "queued" || state == "running") continue;
      if (json) std::printf("%s\n", job.dump(2).c_str());
      else print_job(job);
      return state == "done" ? kExitOk : kExitFailure;
    }
  }
  if (command == "job") {
    if (positional.empty()) throw UsageError("ctl job needs an ID");
    const auto r = client.Get("/api/v1/jobs/" + positional);
    if (!r) no_service(t, r.error());
    return print_answer(r, json, "job");
  }
  // Every mutating command: the token, one POST, the answer printed.
  auto post = [&](const std::string& path, const std::string& body) {
    need_token();
    const auto r = client.Post(path, headers(t), body, "application/json");
    if (!r) no_service(t, r.error());
    return print_answer(r, json, command.c_str());
  };
  auto job_id = [&] {
    if (positional.empty()) throw UsageError("ctl " + command + " needs an ID");
    return positional;
  };
  if (command == "abort") return post("/api/v1/jobs/" + job_id() + "/abort", "");
  if (command == "ack") return post("/api/v1/fault/ack", "");
  if (command == "resume") return post("/api/v1/jobs/" + job_id() + "/resume", "");
  if (command == "reset") return post("/api/v1/reset", "");
  if (command == "resolve") {
    if (!args.has("--plate-at")) throw UsageError("ctl resolve needs --plate-at WHERE");
    return post("/api/v1/custody/resolve", nlohmann::json{{"plate_at", args.text("--plate-at", "")}}.dump());
  }
  if (command == "watch") {
    const std::string job = args.text("--job", "");
    int code = kExitOk;
    client.set_read_timeout(3600, 0);
    std::string buffer;
    const auto r = client.Get("/api/v1/events", [&](const char* data, std::size_t n) {
      buffer.append(data, n);
      for (std::size_t end; (end = buffer.find("\n\n")) != std::string::npos;) {
        const std::string event = buffer.substr(0, end);
        buffer.erase(0, end + 2);
        std::string type, payload;
        std::size_t pos = 0;
        while (pos < event.size()) {
          const std::size_t nl = event.find('\n', pos);
          const std::string line = event.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos);
          if (line.rfind("event: ", 0) == 0) type = line.substr(7);
          if (line.rfind("data: ", 0) == 0) payload = line.substr(6);
          if (nl == std::string::npos) break;
          pos = nl + 1;
        }
        if (type.empty()) continue;
        if (json) std::printf("{\"event\": \"%s\", \"data\": %s}\n", type.c_str(), payload.c_str());
        else if (type != "status") std::printf("%-8s %s\n", type.c_str(), event_line(type, nlohmann::json::parse(payload, nullptr, false)).c_str());
        std::fflush(stdout);
        if (!job.empty() && type == "job") {
          const nlohmann::json d = nlohmann::json::parse(payload, nullptr, false);
          const std::string state = d.is_object() ? d.value("state", "") : "";
          if (d.is_object() && d.value("id", "") == job && state != "queued" && state != "running") {
            code = state == "done" ? kExitOk : kExitFailure;
            return false;
          }
        }
      }
      return true;
    });
    if (!r && r.error() != httplib::Error::Canceled) no_service(t, r.error());
    return code;
  }
  throw UsageError("unknown ctl command '" + command + "' (status, submit, job, watch, abort, ack, resume, reset, resolve)");
}

}  // namespace platehand::tools
