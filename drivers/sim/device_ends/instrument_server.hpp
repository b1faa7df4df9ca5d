#pragma once
// The device side of the HIL instrument interface (drivers/hil_instrument/
// hil_instrument_protocol.hpp): `platehand hil` serves its world's instruments to the
// controller's `type: hil` instrument drivers. Each instrument is the world's own
// SimInstrumentDriver (its plate sensor sees only a seated plate); the HTTP server
// thread calls it under one mutex, as the executor's job thread would. Non-RT.
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "drivers/sim/in_process/sim_lab_drivers.hpp"

namespace platehand::drivers::sim {

struct SimInstrumentServerParams {
  std::string bind_address = "127.0.0.1";
  int port = 0;  // 0: the OS picks (bound_port() says which)
};

class SimInstrumentServer {
 public:
  // Listens; throws std::runtime_error naming the address when it cannot.
  SimInstrumentServer(SimWorld& world, const SimInstrumentServerParams& params);
  ~SimInstrumentServer();
  SimInstrumentServer(const SimInstrumentServer&) = delete;
  SimInstrumentServer& operator=(const SimInstrumentServer&) = delete;

  int bound_port() const noexcept { return bound_port_; }
  // Called (on the server thread, before the answer) after each accepted call, with the
  // instrument and the call's name: the HIL fault script triggers on steps through it.
  void set_call_observer(std::function<void(const std::string&, const std::string&)> observer);
  std::uint64_t requests() const noexcept { return requests_.load(); }
  std::uint64_t calls() const noexcept { return calls_.load(); }

 private:
  struct Server;
  SimWorld& world_;
  std::map<std::string, std::unique_ptr<SimInstrumentDriver>> instruments_;
  std::unique_ptr<Server> server_;
  std::thread thread_;
  int bound_port_ = 0;
  std::mutex mutex_;  // the instruments and the observer
  std::function<void(const std::string&, const std::string&)> observer_;
  std::atomic<std::uint64_t> requests_{0}, calls_{0};
};

}  // namespace platehand::drivers::sim
