// Internal to lib/driver (torch-free): tasks computed on several threads ("lanes") at once and
// consumed one by one in task order, so that what is written does not depend on the lane count.
// A decode step is a chain of small matrix products that one core runs best alone (torch's and
// the BLAS's own thread pools pay a hand-off per product that costs more than the product);
// whole clip batches on separate cores share nothing and need no hand-off.
#pragma once

#include <sched.h>

#include <algorithm>
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "util/status.h"

namespace navidrive::driver {

// Threads to use for `requested` (0: one per core this process may run on).
inline int LaneCount(int requested) {
  if (requested > 0) return requested;
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

// At most this many tasks per lane computed ahead of the consumer (their values wait in memory).
inline constexpr size_t kLaneWindow = 4;

namespace lanes_detail {

// f() for task t, an exception in it an Internal error naming the task.
template <typename F>
auto Guarded(size_t t, F f) -> decltype(f()) {
  try {
    return f();
  } catch (const std::exception& e) {
    return Status::Internal("batch {}: {}", t, e.what());
  }
}

// The tasks' values on their way from the lanes to the consumer.
template <typename T>
class Handoff {
 public:
  Handoff(size_t n, size_t width) : out_(n), window_(kLaneWindow * width) {}

  // A lane's next task: none once all are taken or the run stops.
  std::optional<size_t> Next() {
    std::unique_lock<std::mutex> lock(mu_);
    changed_.wait(lock, [&] { return stop_ || next_ >= out_.size() || next_ < consumed_ + window_; });
    if (stop_ || next_ >= out_.size()) return std::nullopt;
    return next_++;
  }

  // Task t's value; an error stops the lanes taking new tasks (those in flight finish).
  void Put(size_t t, Result<T> value) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = stop_ || !value.ok();
      out_[t].emplace(std::move(value));
    }
    changed_.notify_all();
  }

  // Task t's value, once it is there (tasks taken in order: every task before a failing one is).
  Result<T> Take(size_t t) {
    std::unique_lock<std::mutex> lock(mu_);
    changed_.wait(lock, [&] { return out_[t].has_value(); });
    Result<T> value = std::move(*out_[t]);
    out_[t].reset();
    consumed_ = t + 1;
    lock.unlock();
    changed_.notify_all();
    return value;
  }

  void Stop() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    changed_.notify_all();
  }

 private:
  std::mutex mu_;
  std::condition_variable changed_;
  std::vector<std::optional<Result<T>>> out_;
  size_t window_, next_ = 0, consumed_ = 0;
  bool stop_ = false;
};

}  // namespace lanes_detail

// Runs compute(lane, task) for tasks 0..n-1 on `lanes` threads (lane in [0, lanes): a task owns
// its lane's state while it runs), each lane taking the next task as soon as its last one is done
// (no lane waits for another's batch), at most kLaneWindow tasks per lane ahead of the consumer;
// and consume(task, value) in task order on the calling thread, as each value arrives. The first
// error, of either, stops the run after the tasks in flight: the tasks before a failing one are
// still consumed. An exception in compute or consume is an Internal error naming the task.
template <typename T, typename Compute, typename Consume>
Status RunInLanes(size_t n, int lanes, Compute compute, Consume consume) {
  using lanes_detail::Guarded;
  auto take = [&](size_t t, Result<T> value) -> Status {
    if (!value.ok()) return value.status();
    return Guarded(t, [&]() -> Status { return consume(t, std::move(*value)); });
  };
  const size_t width = std::min(n, static_cast<size_t>(std::max(1, lanes)));
  if (width <= 1) {  // on the calling thread
    for (size_t t = 0; t < n; ++t) NAVI_RETURN_IF_ERROR(take(t, Guarded(t, [&]() -> Result<T> { return compute(0, t); })));
    return Status::Ok();
  }
  lanes_detail::Handoff<T> handoff(n, width);
  std::vector<std::thread> threads;
  for (size_t lane = 0; lane < width; ++lane) {
    threads.emplace_back([&, lane] {
      while (const std::optional<size_t> t = handoff.Next()) {
        handoff.Put(*t, Guarded(*t, [&]() -> Result<T> { return compute(static_cast<int>(lane), *t); }));
      }
    });
  }
  Status st = Status::Ok();
  for (size_t t = 0; t < n && st.ok(); ++t) st = take(t, handoff.Take(t));
  handoff.Stop();
  for (std::thread& th : threads) th.join();
  return st;
}

}  // namespace navidrive::driver
