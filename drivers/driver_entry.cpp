#include "drivers/driver_entry.hpp"

#include <algorithm>
#include <filesystem>

namespace platehand::drivers {

nlohmann::json latency_us(const rt::LatencyHistogram& h) {
  return {{"count", h.count()},
          {"p50", static_cast<double>(h.quantile_ns(0.5)) * 1e-3},
          {"p99", static_cast<double>(h.quantile_ns(0.99)) * 1e-3},
          {"max", static_cast<double>(h.max_ns()) * 1e-3}};
}

void bring_up(hal::LifecycleComponent& c, const std::string& label) {
  auto why = [&c] {
    const std::string e = c.last_error();
    return e.empty() ? std::string("it gave no reason") : e;
  };
  if (c.configure() != hal::CallbackReturn::kSuccess) throw DeviceBringUpError(label + ": configure failed: " + why());
  if (c.activate() != hal::CallbackReturn::kSuccess) throw DeviceBringUpError(label + ": activate failed: " + why());
}

std::string config_dir(const config::DeviceDriverConfig& d) {
  return d.file.empty() || d.file == "<built-in>" ? std::string() : std::filesystem::path(d.file).parent_path().string();
}

SimPeerFactory& need_sim_peers(const BringUpContext& context, const std::string& label) {
  if (context.sim_peers == nullptr)
    throw std::logic_error(label + ": a simulated peer needs the world in this process, and it has none (drivers.instruments: hil)");
  return *context.sim_peers;
}

bool DriverEntry::serves(config::DriverDevice device) const noexcept {
  return std::find(devices.begin(), devices.end(), device) != devices.end();
}

bool DriverEntry::answers_to(const std::string& type) const noexcept {
  return std::find(types.begin(), types.end(), type) != types.end();
}

}  // namespace platehand::drivers
