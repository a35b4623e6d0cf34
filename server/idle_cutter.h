#pragma once
// Cuts calls that go quiet: one thread watches every open upload and runs its cut action once
// when the upload has received nothing for its idle limit.
//
//   IdleCutter cutter;                                   // one per front end
//   IdleCutter::Watch watch = cutter.watch(std::chrono::milliseconds(30'000),
//                                          [&] { finish(DEADLINE_EXCEEDED); });
//   ... on every message received: watch.touch();
//   if (watch.fired()) ...                              // the cut ran
//   // dropping the Watch unregisters it; once its destructor returns the cut never runs
//
// The cut runs on the cutter's thread with the cutter's lock held: keep it short and
// non-blocking (finish a callback call, or ServerContext::TryCancel).
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <set>
#include <thread>

namespace scanrig::service {

class IdleCutter {
 public:
  /// `tick` is how often deadlines are checked (the cut's resolution).
  explicit IdleCutter(std::chrono::milliseconds tick = std::chrono::milliseconds(50));
  ~IdleCutter();
  IdleCutter(const IdleCutter&) = delete;
  IdleCutter& operator=(const IdleCutter&) = delete;

  struct Entry;

  class Watch {
   public:
    Watch() = default;
    Watch(Watch&& other) noexcept;
    Watch& operator=(Watch&& other) noexcept;
    Watch(const Watch&) = delete;
    Watch& operator=(const Watch&) = delete;
    ~Watch();
    /// Something arrived: the idle time starts again.
    void touch();
    /// True once the cut has run.
    bool fired() const;

   private:
    friend class IdleCutter;
    Watch(IdleCutter* owner, std::shared_ptr<Entry> entry);
    void reset();
    IdleCutter* owner_ = nullptr;
    std::shared_ptr<Entry> entry_;
  };

  Watch watch(std::chrono::milliseconds idle, std::function<void()> cut);
  /// Watches registered and not yet fired or dropped.
  size_t active() const;

 private:
  void loop();
  std::chrono::milliseconds tick_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::set<std::shared_ptr<Entry>> entries_;
  std::thread thread_;
};

}  // namespace scanrig::service
