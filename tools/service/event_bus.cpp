// The SSE event bus: a bounded queue per subscriber.
#include "tools/service/event_bus.hpp"

namespace platehand::app {

std::shared_ptr<EventBus::Subscriber> EventBus::subscribe() {
  auto s = std::make_shared<Subscriber>();
  const std::lock_guard lock(mutex_);
  subscribers_.push_back(s);
  return s;
}

void EventBus::unsubscribe(const std::shared_ptr<Subscriber>& s) {
  const std::lock_guard lock(mutex_);
  std::erase(subscribers_, s);
}

void EventBus::publish(const std::string& type, const nlohmann::json& data) {
  const std::string text = "event: " + type + "\ndata: " + data.dump() + "\n\n";
  const std::lock_guard lock(mutex_);
  for (const auto& s : subscribers_) {
    {
      const std::lock_guard sl(s->mutex);
      s->queue.push_back(text);
      while (s->queue.size() > 1000) s->queue.pop_front();  // a slow reader loses the oldest
    }
    s->ready.notify_all();
  }
}

void EventBus::close_all() {
  const std::lock_guard lock(mutex_);
  for (const auto& s : subscribers_) {
    {
      const std::lock_guard sl(s->mutex);
      s->closed = true;
    }
    s->ready.notify_all();
  }
}

}  // namespace platehand::app
