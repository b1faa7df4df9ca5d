#pragma once
// The listen loop shared by platehand hil's HTTP device sides (MiR, instruments, MJPEG camera).
// Non-RT.

#include <string>
#include <thread>

namespace httplib {
class Server;
}

namespace platehand::drivers::sim {

// Binds `server` to bind_address:port (port 0: any free port), runs its listen loop on
// `listener`, and returns once the loop runs, so that a later stop() is not lost. Returns the
// bound port. Throws std::runtime_error "<what> cannot listen on ADDRESS:PORT".
int listen_in_background(httplib::Server& server, const std::string& bind_address, int port, const std::string& what,
                         std::thread& listener);

// Stops the listen loop started above and joins it.
void stop_listening(httplib::Server& server, std::thread& listener) noexcept;

}  // namespace platehand::drivers::sim
