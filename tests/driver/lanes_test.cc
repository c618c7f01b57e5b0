#include "driver/sample/lanes.h"

#include <gtest/gtest.h>

#include "driver/driver.h"
#include "driver_fixture.h"

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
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

// One slow task does not hold the other lane: while task 0 runs, lane 1 takes every task the
// window allows (kLaneWindow per lane ahead of the consumer, which waits for task 0).
TEST(Lanes, ALaneTakesTheNextTaskWithoutWaitingForTheOther) {
  std::vector<std::atomic<int>> lane_of(6);
  std::atomic<int> started{0};
  const Status st = RunInLanes<int>(
      6, 2,
      [&](int lane, size_t t) -> Result<int> {
        ++started;
        for (int ms = 0; t == 0 && started.load() < 6 && ms < 2000; ++ms) {
          std::this_thread::sleep_for(std::chrono::milliseconds(1));
        }
        lane_of[t] = lane;
        return 0;
      },
      [](size_t, int) { return Status::Ok(); });
  ASSERT_TRUE(st.ok());
  for (size_t t = 1; t < 6; ++t) EXPECT_NE(lane_of[t].load(), lane_of[0].load()) << "task " << t;
}

// The consumer bounds how far the lanes run ahead: with task 0 held, no more than the window's
// tasks start.
TEST(Lanes, LanesRunNoFurtherAheadThanTheWindow) {
  std::atomic<int> started{0};
  const size_t n = 4 * kLaneWindow * 2;
  const Status st = RunInLanes<int>(
      n, 2,
      [&](int, size_t t) -> Result<int> {
        ++started;
        if (t == 0) {  // until the other lane has taken what the window allows (2 s at most), then a while more
          const int window = static_cast<int>(kLaneWindow * 2);
          for (int ms = 0; started.load() < window && ms < 2000; ++ms) {
            std::this_thread::sleep_for(std::chrono::milliseconds(1));
          }
          std::this_thread::sleep_for(std::chrono::milliseconds(30));
          EXPECT_EQ(started.load(), window);
        }
        return 0;
      },
      [](size_t, int) { return Status::Ok(); });
  ASSERT_TRUE(st.ok());
  EXPECT_EQ(started.load(), static_cast<int>(n));
}

TEST(Lanes, RunsTheLanesAtOnce) {
  std::atomic<int> running{0}, most{0};
  const Status st = RunInLanes<int>(
      4, 2,
      [&](int, size_t) -> Result<int> {
        const int now = ++running;
        for (int m = most.load(); now > m && !most.compare_exchange_weak(m, now);) {
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(30));
        --running;
        return 0;
      },
      [](size_t, int) { return Status::Ok(); });
  ASSERT_TRUE(st.ok());
  EXPECT_EQ(most.load(), 2);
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
