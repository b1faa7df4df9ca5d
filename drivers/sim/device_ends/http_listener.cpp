#include "drivers/sim/device_ends/http_listener.hpp"

#include <chrono>
#include <stdexcept>

// Last: <resolv.h> under httplib defines `_res`, which Eigen's headers use as a name.
#include <httplib.h>

namespace platehand::drivers::sim {

int listen_in_background(httplib::Server& server, const std::string& bind_address, int port, const std::string& what,
                         std::thread& listener) {
  const int bound_port =
      port == 0 ? server.bind_to_any_port(bind_address) : (server.bind_to_port(bind_address, port) ? port : -1);
  if (bound_port <= 0) throw std::runtime_error(what + " cannot listen on " + bind_address + ":" + std::to_string(port));
  listener = std::thread([&server] { server.listen_after_bind(); });
  // httplib's stop() before the listen loop runs would be lost, and the join would hang.
  for (int ms = 0; ms < 5000 && !server.is_running(); ++ms) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return bound_port;
}

void stop_listening(httplib::Server& server, std::thread& listener) noexcept {
  server.stop();
  if (listener.joinable()) listener.join();
}

}  // namespace platehand::drivers::sim
