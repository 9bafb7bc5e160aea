#include "keepout/common/read_limits.h"

#include <gtest/gtest.h>

#include "keepout/common/error.h"

namespace keepout {
namespace {

TEST(ReadLimitsTest, CountsAboveTheLimitAreErrorsThatNameTheOption) {
  const ReadLimits defaults = GetReadLimits();
  EXPECT_EQ(defaults.max_points, 50'000'000u);
  EXPECT_EQ(defaults.max_faces, 100'000'000u);
  EXPECT_NO_THROW(CheckPointCount(50'000'000, "POINTS"));
  try {
    CheckPointCount(50'000'001, "header: POINTS");
    ADD_FAILURE() << "50000001 points passed";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(),
                 "header: POINTS declares 50000001 points; keepout reads at most 50000000 "
                 "(--max-points raises the limit)");
  }
  {
    const ScopedReadLimits limits({10, 20});
    EXPECT_NO_THROW(CheckFaceCount(20, "element face"));
    EXPECT_THROW(CheckFaceCount(21, "element face"), InputError);
    EXPECT_THROW(CheckPointCount(11, "POINTS"), InputError);
    {
      const ScopedReadLimits none(ReadLimits::None());
      EXPECT_NO_THROW(CheckPointCount(SIZE_MAX, "POINTS"));
    }
    EXPECT_THROW(CheckPointCount(11, "POINTS"), InputError);  // restored to {10, 20}
  }
  EXPECT_EQ(GetReadLimits().max_points, defaults.max_points);  // restored to the defaults
  EXPECT_NO_THROW(CheckPointCount(11, "POINTS"));
}

}  // namespace
}  // namespace keepout
