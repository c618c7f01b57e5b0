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

// Runs compute(lane, task) for tasks 0..n-1 on `lanes` threads (lane in [0, lanes): a task owns
// its lane's state while it runs), each lane taking the next task as soon as its last one is done
// (no lane waits for another's batch), at most kLaneWindow tasks per lane ahead of the consumer;
// and consume(task, value) in task order on the calling thread, as each value arrives. The first
// error, of either, stops the run after the tasks in flight: the tasks before a failing one are
// still consumed. An exception in compute is an Internal error naming the task.
inline constexpr size_t kLaneWindow = 4;

template <typename T, typename Compute, typename Consume>
Status RunInLanes(size_t n, int lanes, Compute compute, Consume consume) {
  auto guarded = [&compute](int lane, size_t t) -> Result<T> {
    try {
      return compute(lane, t);
    } catch (const std::exception& e) {
      return Status::Internal("batch {}: {}", t, e.what());
    }
  };
  const size_t width = std::min(n, static_cast<size_t>(std::max(1, lanes)));
  if (width <= 1) {
    for (size_t t = 0; t < n; ++t) {
      Result<T> r = guarded(0, t);
      if (!r.ok()) return r.status();
      RETURN_IF_ERROR(consume(t, std::move(*r)));
    }
    return Status::Ok();
  }
  std::mutex mu;
  std::condition_variable changed;
  std::vector<std::optional<Result<T>>> out(n);
  size_t next = 0, consumed = 0;
  bool stop = false;
  auto work = [&](int lane) {
    std::unique_lock<std::mutex> lock(mu);
    for (;;) {
      changed.wait(lock, [&] { return stop || next >= n || next < consumed + kLaneWindow * width; });
      if (stop || next >= n) return;
      const size_t t = next++;
      lock.unlock();
      Result<T> r = guarded(lane, t);
      lock.lock();
      if (!r.ok()) stop = true;  // no new tasks; those in flight finish
      out[t].emplace(std::move(r));
      changed.notify_all();
    }
  };
  std::vector<std::thread> threads;
  for (size_t lane = 0; lane < width; ++lane) threads.emplace_back(work, static_cast<int>(lane));
  auto finish = [&](Status st) {
    {
      std::lock_guard<std::mutex> lock(mu);
      stop = true;
    }
    changed.notify_all();
    for (std::thread& th : threads) th.join();
    return st;
  };
  for (size_t t = 0; t < n; ++t) {
    std::optional<Result<T>> r;
    {
      std::unique_lock<std::mutex> lock(mu);
      changed.wait(lock, [&] { return out[t].has_value(); });
      r = std::move(out[t]);
      out[t].reset();
      consumed = t + 1;
    }
    changed.notify_all();
    if (!r->ok()) return finish(r->status());
    Status st = Status::Ok();
    try {
      st = consume(t, std::move(**r));
    } catch (const std::exception& e) {
      st = Status::Internal("batch {}: {}", t, e.what());
    }
    if (!st.ok()) return finish(st);
  }
  return finish(Status::Ok());
}

}  // namespace navidrive::driver
