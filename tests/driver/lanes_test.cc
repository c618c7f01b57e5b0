#include "driver/sample/lanes.h"

#include <gtest/gtest.h>

#include "driver/driver.h"
#include "driver_fixture.h"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

namespace navidrive::driver {
namespace {

// Task t sleeps longer the earlier it is, so that with several lanes the later tasks finish
// first: the consumer must still see them in task order.
TEST(Lanes, ConsumesInTaskOrderWhateverFinishesFirst) {
  for (int lanes : {1, 2, 3, 8}) {
    std::vector<size_t> seen;
    std::vector<std::atomic<int>> lane_of(7);
    for (auto& l : lane_of) l = -1;
    const Status st = RunInLanes<size_t>(
        7, lanes,
        [&](int lane, size_t t) -> Result<size_t> {
          std::this_thread::sleep_for(std::chrono::milliseconds(2 * (7 - static_cast<int>(t))));
          lane_of[t] = lane;
          return t * t;
        },
        [&](size_t t, size_t v) {
          EXPECT_EQ(v, t * t);
          seen.push_back(t);
          return Status::Ok();
        });
    ASSERT_TRUE(st.ok()) << st.ToString();
    EXPECT_EQ(seen, (std::vector<size_t>{0, 1, 2, 3, 4, 5, 6})) << lanes << " lanes";
    for (size_t t = 0; t < 7; ++t) {
      EXPECT_GE(lane_of[t].load(), 0);
      EXPECT_LT(lane_of[t].load(), std::min(lanes, 7));
    }
  }
}

// A count the lanes raise and a test waits on, with a deadline: a lane layout that cannot reach
// the count (one lane waiting for another) fails the wait instead of hanging the test.
class Gate {
 public:
  void Raise() {
    std::lock_guard<std::mutex> lock(mu_);
    ++count_;
    cv_.notify_all();
  }
  // True once the count reaches `n`; false when 10 s pass first.
  bool WaitFor(int n) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, std::chrono::seconds(10), [&] { return count_ >= n; });
  }
  int count() {
    std::lock_guard<std::mutex> lock(mu_);
    return count_;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  int count_ = 0;
};

// One slow task does not hold the other lane: task 0 returns only once tasks 1..5 have all run,
// which the other lane alone can do (5 tasks are within the window of kLaneWindow per lane).
TEST(Lanes, ALaneTakesTheNextTaskWithoutWaitingForTheOther) {
  std::vector<std::atomic<int>> lane_of(6);
  Gate others_done;
  std::atomic<bool> waited{false};
  const Status st = RunInLanes<int>(
      6, 2,
      [&](int lane, size_t t) -> Result<int> {
        lane_of[t] = lane;
        if (t == 0) {
          waited = others_done.WaitFor(5);
        } else {
          others_done.Raise();
        }
        return 0;
      },
      [](size_t, int) { return Status::Ok(); });
  ASSERT_TRUE(st.ok());
  EXPECT_TRUE(waited.load()) << "tasks 1..5 did not all run while task 0 was held";
  for (size_t t = 1; t < 6; ++t) EXPECT_NE(lane_of[t].load(), lane_of[0].load()) << "task " << t;
}

// The consumer bounds how far the lanes run ahead: with task 0 held, the other lane starts the
// window's tasks (kLaneWindow per lane) and no more. That no further task starts can only be seen
// over a while: task 0 holds on for 30 ms after the window is full.
TEST(Lanes, LanesRunNoFurtherAheadThanTheWindow) {
  Gate started;
  const size_t n = 4 * kLaneWindow * 2;
  const int window = static_cast<int>(kLaneWindow * 2);
  const Status st = RunInLanes<int>(
      n, 2,
      [&](int, size_t t) -> Result<int> {
        started.Raise();
        if (t == 0) {
          EXPECT_TRUE(started.WaitFor(window)) << "the other lane did not fill the window";
          std::this_thread::sleep_for(std::chrono::milliseconds(30));
          EXPECT_EQ(started.count(), window);
        }
        return 0;
      },
      [](size_t, int) { return Status::Ok(); });
  ASSERT_TRUE(st.ok());
  EXPECT_EQ(started.count(), static_cast<int>(n));
}

// Both lanes are inside a task at once: each of the first two tasks waits for the other to start.
TEST(Lanes, RunsTheLanesAtOnce) {
  Gate inside;
  std::atomic<int> met{0};
  const Status st = RunInLanes<int>(
      4, 2,
      [&](int, size_t t) -> Result<int> {
        inside.Raise();
        if (t < 2 && inside.WaitFor(2)) ++met;
        return 0;
      },
      [](size_t, int) { return Status::Ok(); });
  ASSERT_TRUE(st.ok());
  EXPECT_EQ(met.load(), 2) << "the first two tasks never ran at the same time";
}

TEST(Lanes, FirstErrorStopsTheRunAndIsReturned) {
  std::vector<size_t> consumed;
  std::atomic<int> computed{0};
  const Status st = RunInLanes<int>(
      10, 2,
      [&](int, size_t t) -> Result<int> {
        ++computed;
        if (t == 3) return Status::InvalidArgument("clip {} is bad", t);
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        return static_cast<int>(t);
      },
      [&](size_t t, int) {
        consumed.push_back(t);
        return Status::Ok();
      });
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.ToString().find("clip 3 is bad"), std::string::npos) << st.ToString();
  EXPECT_EQ(consumed, (std::vector<size_t>{0, 1, 2}));  // the tasks before the failing one are written
  EXPECT_LE(computed.load(), 5);                        // at most the one in flight beside it after it
}

TEST(Lanes, AnExceptionBecomesAnErrorNamingTheBatch) {
  const Status st = RunInLanes<int>(
      3, 2,
      [](int, size_t t) -> Result<int> {
        if (t == 1) throw std::runtime_error("out of memory");
        return 0;
      },
      [](size_t, int) { return Status::Ok(); });
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.ToString().find("batch 1: out of memory"), std::string::npos) << st.ToString();
}

TEST(Lanes, ConsumerErrorStops) {
  int consumed = 0;
  const Status st = RunInLanes<int>(
      6, 3, [](int, size_t) -> Result<int> { return 0; },
      [&](size_t t, int) {
        ++consumed;
        return t == 1 ? Status::IOError("disk full") : Status::Ok();
      });
  EXPECT_FALSE(st.ok());
  EXPECT_EQ(consumed, 2);
}

TEST(Lanes, LaneCountTakesTheRequestOrTheCores) {
  EXPECT_EQ(LaneCount(3), 3);
  cpu_set_t set;
  ASSERT_EQ(sched_getaffinity(0, sizeof set, &set), 0);
  EXPECT_EQ(LaneCount(0), CPU_COUNT(&set));
}

std::string Bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The predictions shard is the same file whatever --threads: one clip per batch, so that every
// lane decodes, with and without --samples (whose consensus re-encodes texts on the lanes).
TEST(Lanes, PredictWritesTheSameBytesOnAnyThreadCount) {
  using namespace navidrive::driver::testing;
  const std::filesystem::path data = TempDir("lanes_data"), model = TempDir("lanes_model");
  WriteShards(data, FourRows());
  TrainOptions o = TinyTrain(data, model);
  o.max_steps = 2;
  ASSERT_TRUE(Train(o).ok());
  for (int samples : {0, 8}) {
    std::vector<std::string> outs;
    for (int threads : {1, 2, 3}) {
      PredictOptions p;
      p.model_dir = model.string();
      p.shards = PathsIn(data);
      p.out_path = (model / ("pred" + std::to_string(samples) + "_" + std::to_string(threads) + ".arrow")).string();
      p.k = 3;
      p.samples = samples;
      p.batch_size = 1;
      p.threads = threads;
      auto ps = Predict(p);
      ASSERT_TRUE(ps.ok()) << ps.status().ToString();
      EXPECT_EQ(ps->rows, 4);
      outs.push_back(Bytes(p.out_path));
      ASSERT_FALSE(outs.back().empty());
    }
    EXPECT_EQ(outs[0], outs[1]) << "samples " << samples;
    EXPECT_EQ(outs[0], outs[2]) << "samples " << samples;
  }
}

}  // namespace
}  // namespace navidrive::driver
