#include <gtest/gtest.h>

#include <stdexcept>

#include "util/catch.h"
#include "util/status.h"

namespace navidrive {
namespace {

Result<int> Half(int x) {
  if (x % 2 != 0) return Status::InvalidData("row {}: {} is odd", 3, x);
  return x / 2;
}

Result<int> Quarter(int x) {
  NAVI_ASSIGN_OR_RETURN(int h, Half(x));
  NAVI_ASSIGN_OR_RETURN(int q, Half(h));
  return q;
}

Status Check(int x) {
  NAVI_RETURN_IF_ERROR(Half(x));
  return Status::Ok();
}

TEST(Status, ResultCarriesValueOrError) {
  EXPECT_EQ(Quarter(12).value(), 3);
  const auto r = Quarter(6);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidData);
  EXPECT_EQ(r.status().ToString(), "invalid data: row 3: 3 is odd");
  EXPECT_TRUE(Check(4).ok());
  EXPECT_EQ(Check(5).WithContext("clips.arrow").message(), "clips.arrow: row 3: 5 is odd");
}

TEST(StatusDeathTest, TheValueOfAnErrorAbortsWithItsStatus) {
  const Result<int> r = Half(3);
  EXPECT_DEATH((void)r.ValueOrDie(), "value of an error Result.*row 3: 3 is odd");
  EXPECT_DEATH((void)r.value(), "row 3: 3 is odd");
  EXPECT_DEATH((void)*r, "row 3: 3 is odd");
  EXPECT_EQ(Half(8).ValueOrDie(), 4);
}

TEST(Status, NoExceptionCrossesCatchExceptions) {
  const Result<int> thrown = CatchExceptions("driver-sft train", []() -> Result<int> {
    throw std::runtime_error("Expected a proper Tensor but got None");
  });
  ASSERT_FALSE(thrown.ok());
  EXPECT_EQ(thrown.status().code(), StatusCode::kInternal);
  EXPECT_EQ(thrown.status().message(), "driver-sft train: Expected a proper Tensor but got None");
  const Status other = CatchExceptions("driver-sft predict", []() -> Status { throw 7; });
  EXPECT_EQ(other.message(), "driver-sft predict: an exception that is not a std::exception");
  // What fn returns passes through untouched, errors included.
  EXPECT_EQ(CatchExceptions("s", [] { return Quarter(12); }).value(), 3);
  EXPECT_EQ(CatchExceptions("s", [] { return Quarter(6); }).status().message(), "row 3: 3 is odd");
}

}  // namespace
}  // namespace navidrive
