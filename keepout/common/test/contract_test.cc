#include "keepout/common/contract.h"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>

#include <gtest/gtest.h>

namespace keepout {
namespace {

template <typename F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(ContractTest, ValuesAreShownAsTheShortestTextThatReadsBack) {
  EXPECT_EQ(ShowValue(-1.0), "-1");
  EXPECT_EQ(ShowValue(0.1), "0.1");
  EXPECT_EQ(ShowValue(1e300), "1e+300");
  EXPECT_EQ(ShowValue(std::nan("")), "nan");
  EXPECT_EQ(ShowValue(-std::numeric_limits<double>::infinity()), "-inf");
  EXPECT_EQ(ShowValue(0.30000000000000004), "0.30000000000000004");
  for (const double v : {0.1, 1.0 / 3, 5e-324, 1.7976931348623157e308, -2.5e-7})
    EXPECT_EQ(std::strtod(ShowValue(v).c_str(), nullptr), v) << ShowValue(v);
  EXPECT_EQ(ShowValue(7), "7");
  EXPECT_EQ(ShowValue(true), "true");
  EXPECT_EQ(ShowValue("x"), "'x'");
}

TEST(ContractTest, SettingChecksNameTheSettingTheRuleAndTheValue) {
  EXPECT_EQ(ErrorOf([] { RequireAtLeast("haptics.kp", -1, 0); }),
            "haptics.kp must be finite and >= 0, got -1");
  EXPECT_EQ(ErrorOf([] { RequireAtLeast("haptics.kp", NAN, 0); }),
            "haptics.kp must be finite and >= 0, got nan");
  EXPECT_EQ(ErrorOf([] { RequireAbove("haptics.ramp_s", 0, 0); }),
            "haptics.ramp_s must be finite and > 0, got 0");
  EXPECT_EQ(ErrorOf([] { RequireWithin("haptics.rate_hz", 5.0, 10.0, 20000.0); }),
            "haptics.rate_hz must be in [10, 20000], got 5");
  EXPECT_EQ(ErrorOf([] { RequireWithin("haptics.rate_hz", INFINITY, 10.0, 20000.0); }),
            "haptics.rate_hz must be in [10, 20000], got inf");
  EXPECT_EQ(ErrorOf([] { RequireWithin("pointer.build_threads", 0, 1, 64); }),
            "pointer.build_threads must be a whole number in [1, 64], got 0");
  EXPECT_EQ(ErrorOf([] { RequireFinite("frames.motion_scale", -INFINITY); }),
            "frames.motion_scale must be finite, got -inf");
  EXPECT_EQ(ErrorOf([] { Require(false, "profile", "dvrk2 or dvrk1", std::string("dvrk3")); }),
            "profile must be dvrk2 or dvrk1, got 'dvrk3'");
  // What passes, passes.
  EXPECT_EQ(ErrorOf([] { RequireAtLeast("x", 0, 0); }), "no error");
  EXPECT_EQ(ErrorOf([] { RequireWithin("x", 20000.0, 10.0, 20000.0); }), "no error");
  EXPECT_EQ(ErrorOf([] { RequireWithin("x", 64, 1, 64); }), "no error");
}

TEST(ContractTest, ThrowUnlessNamesTheExpressionAndEachValue) {
  const double close = 0.5, open = 0.45;
  EXPECT_EQ(ErrorOf([&] { KEEPOUT_THROW_UNLESS(close < open, close, open); }),
            "failed: close < open (close = 0.5, open = 0.45)");
  // Values that are expressions with commas of their own keep them.
  auto clamp = [](double v, double lo, double hi) { return v < lo ? lo : v > hi ? hi : v; };
  EXPECT_EQ(ErrorOf([&] { KEEPOUT_THROW_UNLESS(open > 1, clamp(open, 0, 1), open * 2); }),
            "failed: open > 1 (clamp(open, 0, 1) = 0.45, open * 2 = 0.9)");
  EXPECT_EQ(ErrorOf([&] { KEEPOUT_THROW_UNLESS(close == open); }), "failed: close == open");
  EXPECT_EQ(ErrorOf([&] { KEEPOUT_THROW_UNLESS(open < close, open); }), "no error");
}

#if !defined(NDEBUG) || defined(KEEPOUT_DASSERT_ON)
TEST(ContractDeathTest, DassertAbortsWithTheExpressionInCheckedBuilds) {
  const int n = 3;
  EXPECT_DEATH(KEEPOUT_DASSERT(n == 4), "internal invariant failed: n == 4 at .*contract_test.cc");
  KEEPOUT_DASSERT(n == 3);  // holds: nothing happens
}
#else
TEST(ContractTest, DassertIsNotEvaluatedInReleaseBuilds) {
  int evaluated = 0;
  KEEPOUT_DASSERT(++evaluated == 100);
  EXPECT_EQ(evaluated, 0);
}
#endif

}  // namespace
}  // namespace keepout
