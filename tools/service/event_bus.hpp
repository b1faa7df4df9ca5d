#pragma once
// The service's events for its SSE stream (GET /api/v1/events). Thread-safe; non-RT.
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace platehand::app {

// Events for the SSE stream: a bounded queue per subscriber, dropped when it falls behind.
class EventBus {
 public:
  struct Subscriber {
    std::mutex mutex;
    std::condition_variable ready;
    std::deque<std::string> queue;  // rendered "event: T\ndata: JSON\n\n"
    bool closed = false;
  };
  std::shared_ptr<Subscriber> subscribe();
  void unsubscribe(const std::shared_ptr<Subscriber>& s);
  void publish(const std::string& type, const nlohmann::json& data);
  void close_all();

 private:
  std::mutex mutex_;
  std::vector<std::shared_ptr<Subscriber>> subscribers_;
};

}  // namespace platehand::app
