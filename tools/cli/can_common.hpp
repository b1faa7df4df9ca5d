#pragma once
// Shared by the CAN bring-up commands (can dump, ft, gripper, sim can-device): frame
// text, id lists, and a real-time pacing helper. Non-RT tool code.
#include <array>
#include <cstdint>
#include <string>

#include "drivers/can/can_frame.hpp"
#include "drivers/robotous_rft/rft_codec.hpp"

namespace platehand::tools {

// "CMD,RESP1,RESP2" with decimal or 0x-hex ids; UsageError naming `flag` otherwise.
drivers::robotous_rft::RftIds parse_rft_ids(const std::string& text, const std::string& flag);
// One candump-style line: "  123   [8]  01 02 ..." (no newline).
std::string frame_text(const drivers::can::CanFrame& f);
// What a frame means for the devices we know (RFT with these ids, CANopen by COB-ID).
std::string describe_frame(const drivers::can::CanFrame& f, const drivers::robotous_rft::RftIds& rft);

}  // namespace platehand::tools
