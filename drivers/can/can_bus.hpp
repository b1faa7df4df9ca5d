#pragma once
// One transport interface for every CAN bus: a raw SocketCAN socket, python-can's UDP
// multicast format, a candump log replay, or an in-process cable (tests, sim).
//
// Threading: send() and receive() are RT-safe. They are non-blocking system calls (or
// ring operations) made on the RT thread itself: a 1 kHz cycle with a handful of frames
// costs a few microseconds of syscalls, and the kernel's socket buffer is already the
// queue between the wire and the loop, so a receive thread would only add a context
// switch and a hand-off per frame. Opening, filters and closing are non-RT.
#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>

#include "drivers/can/can_frame.hpp"

namespace platehand::drivers::can {

// The controller's error state, from error frames (socketcan) or the transport's health.
enum class BusState : std::uint8_t { kActive, kErrorWarning, kErrorPassive, kBusOff };
const char* to_string(BusState state) noexcept;

enum class SendStatus : std::uint8_t { kOk, kQueueFull, kInvalidFrame, kBusOff, kError };
const char* to_string(SendStatus status) noexcept;

// Faults are counted, never thrown, once a bus is open.
struct BusCounters {
  std::uint64_t rx_frames = 0;
  std::uint64_t tx_frames = 0;
  std::uint64_t tx_queue_full = 0;     // ENOBUFS / EAGAIN: dropped, never retried in a loop
  std::uint64_t tx_errors = 0;
  std::uint64_t rx_errors = 0;         // socket errors on receive
  std::uint64_t rx_kernel_drops = 0;   // SO_RXQ_OVFL: frames the kernel dropped for a full buffer
  std::uint64_t rx_malformed = 0;      // datagrams or log lines that did not decode
  std::uint64_t error_frames = 0;
  std::uint64_t bus_off = 0;
  std::uint64_t restarted = 0;
  std::uint64_t controller_errors = 0;
  std::uint64_t protocol_errors = 0;
  std::uint64_t record_drops = 0;      // frames the recorder could not keep up with
};

// RT. An error frame's effect on the controller's state and counters, as SocketCAN
// reports it (linux/can/error.h): bus-off, restarted, protocol and controller errors.
// Shared by every transport that carries error frames (socketcan, python-can's udp).
void account_error_frame(const CanFrame& frame, BusState& state, BusCounters& counters) noexcept;

class BusError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class CanBus {
 public:
  virtual ~CanBus() = default;

  // Non-RT. Only these standard/extended ids are delivered (error frames always are).
  // An empty list delivers everything (dump tools).
  virtual void set_receive_filter(std::span<const std::uint32_t> ids) = 0;
  // RT. Never blocks; a full queue is kQueueFull and counted.
  [[nodiscard]] virtual SendStatus send(const CanFrame& frame) noexcept = 0;
  // RT. Fills up to out.size() frames that are waiting now; returns how many. Never blocks.
  [[nodiscard]] virtual std::size_t receive(std::span<CanFrame> out) noexcept = 0;
  // Non-RT: wait until a frame may be readable, up to timeout (tools only).
  virtual void wait_readable(std::int64_t timeout_ns) = 0;

  virtual BusState state() const noexcept = 0;
  virtual const BusCounters& counters() const noexcept = 0;
  // The spec it was opened from, e.g. "socketcan:can0"; the interface name goes into logs.
  virtual const std::string& spec() const noexcept = 0;
  virtual const std::string& channel() const noexcept = 0;
  // True once a replayed log is exhausted (always false for live buses).
  virtual bool finished() const noexcept { return false; }
};

struct BusOptions {
  std::string spec;         // socketcan:IFACE | udp:GROUP:PORT[@IFACE] | udp:[V6GROUP]:PORT | log:FILE[:fast] | mem:NAME
  std::string record_path;  // when set, every frame sent and received is appended here in candump -l format
  int receive_buffer_bytes = 1 << 20;
};

// Non-RT. Throws BusError naming the spec and the reason (missing interface, no PF_CAN, ...).
std::unique_ptr<CanBus> open_can_bus(const BusOptions& options);
inline std::unique_ptr<CanBus> open_can_bus(const std::string& spec) { return open_can_bus(BusOptions{spec, {}, 1 << 20}); }

// For a bring-up error on a udp: bus left on lo: how to reach a python-can peer, which
// joins the group on the default route's interface. Empty for every other spec.
std::string udp_peer_hint(const std::string& spec);

// The spec grammar, for --help texts.
inline constexpr const char* kBusSpecHelp =
    "socketcan:IFACE (raw PF_CAN socket), udp:GROUP:PORT[@IFACE] or udp:[V6GROUP]:PORT[@IFACE] (python-can\n"
    "udp_multicast; on lo unless @IFACE says otherwise), "
    "log:FILE[:fast] (replay a candump -l log at its recorded pace, or as fast as read), mem:NAME (in-process cable)";

}  // namespace platehand::drivers::can
