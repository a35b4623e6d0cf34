#include "server/idle_cutter.h"

#include <vector>

namespace scanrig::service {

using SteadyClock = std::chrono::steady_clock;

struct IdleCutter::Entry {
  std::chrono::milliseconds idle{0};
  std::function<void()> cut;
  std::atomic<int64_t> last_ns{0};  ///< steady-clock time of the last touch
  std::atomic<bool> fired{false};
};

namespace {
int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(SteadyClock::now().time_since_epoch())
      .count();
}
}  // namespace

IdleCutter::IdleCutter(std::chrono::milliseconds tick) : tick_(tick) {
  thread_ = std::thread([this] { loop(); });
}

IdleCutter::~IdleCutter() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

IdleCutter::Watch IdleCutter::watch(std::chrono::milliseconds idle, std::function<void()> cut) {
  auto entry = std::make_shared<Entry>();
  entry->idle = idle;
  entry->cut = std::move(cut);
  entry->last_ns = now_ns();
  std::lock_guard lock(mutex_);
  entries_.insert(entry);
  return Watch(this, std::move(entry));
}

size_t IdleCutter::active() const {
  std::lock_guard lock(mutex_);
  return entries_.size();
}

void IdleCutter::loop() {
  std::unique_lock lock(mutex_);
  while (!stop_) {
    cv_.wait_for(lock, tick_);
    const int64_t now = now_ns();
    std::vector<std::shared_ptr<Entry>> due;
    for (const auto& e : entries_) {
      if (now - e->last_ns.load() >= std::chrono::nanoseconds(e->idle).count()) due.push_back(e);
    }
    // The cut runs under the lock, so a Watch being dropped waits for it and never sees a cut
    // after its destructor returned.
    for (const auto& e : due) {
      entries_.erase(e);
      e->fired = true;
      e->cut();
    }
  }
}

IdleCutter::Watch::Watch(IdleCutter* owner, std::shared_ptr<Entry> entry)
    : owner_(owner), entry_(std::move(entry)) {}

IdleCutter::Watch::Watch(Watch&& other) noexcept
    : owner_(other.owner_), entry_(std::move(other.entry_)) {
  other.owner_ = nullptr;
}

IdleCutter::Watch& IdleCutter::Watch::operator=(Watch&& other) noexcept {
  if (this != &other) {
    reset();
    owner_ = other.owner_;
    entry_ = std::move(other.entry_);
    other.owner_ = nullptr;
  }
  return *this;
}

IdleCutter::Watch::~Watch() { reset(); }

void IdleCutter::Watch::reset() {
  if (owner_ && entry_) {
    std::lock_guard lock(owner_->mutex_);
    owner_->entries_.erase(entry_);
  }
  owner_ = nullptr;
  entry_.reset();
}

void IdleCutter::Watch::touch() {
  if (entry_) entry_->last_ns = now_ns();
}

bool IdleCutter::Watch::fired() const { return entry_ && entry_->fired.load(); }

}  // namespace scanrig::service
