#pragma once
// The Python helpers the binary runs (statistics, plots): found beside the binary, in
// ../share/platehand after `cmake --install`, or in the source tree it was built from;
// run by argv through posix_spawn, never through a shell. Non-RT.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <string>
#include <vector>

extern char** environ;

namespace platehand::tools {

inline std::string helper_script(const std::string& name) {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    for (const auto& candidate : {self.parent_path() / name, self.parent_path().parent_path() / "share" / "platehand" / name})
      if (std::filesystem::exists(candidate)) return candidate.string();
  }
  return std::string(PLATEHAND_SOURCE_DIR) + "/tools/" + name;
}

// Runs args[0] with args (no shell), stdout into `out_file`; returns the exit status.
inline int run_program(const std::vector<std::string>& args, const std::filesystem::path& out_file) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return -1;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace platehand::tools
