#include "keepout/haptics/link_guard.h"

#include <vector>

#include <gtest/gtest.h>

namespace keepout {
namespace {

// The MTM behind the guard: it holds the last wrench forwarded to it (no timeout), as the dVRK.
struct Master {
  double applied = 0;
  int messages = 0;
};

// Runs a stream of (arrival time, force) through the guard with its 1 ms timer, from 0 to
// `until` s; returns what the master held at each millisecond.
std::vector<double> Relay(LinkGuard& guard, const std::vector<std::pair<double, double>>& stream,
                          double until, Master* master) {
  std::vector<double> held;
  std::size_t next = 0;
  for (int ms = 0; ms <= static_cast<int>(until * 1000); ++ms) {
    const double now = ms * 1e-3;
    for (; next < stream.size() && stream[next].first <= now; ++next) {
      if (guard.OnMessage(stream[next].first, stream[next].second == 0)) {
        master->applied = stream[next].second;
        ++master->messages;
      }
    }
    if (guard.OnTimer(now)) {
      master->applied = 0;
      ++master->messages;
    }
    held.push_back(master->applied);
  }
  return held;
}

TEST(LinkGuardTest, ALinkCutZeroesTheMasterAndTheBurstAfterItIsDropped) {
  LinkGuard guard;
  Master master;
  std::vector<std::pair<double, double>> stream;
  // 1 kHz at 2 N from 0.1 s (half a millisecond off the timer's ticks) to 0.3 s; the link is cut
  // at 0.3 s; at 0.5 s it comes back and TCP delivers the 200 held-back wrenches (at 3 N, sent
  // during the cut) 2 us apart; the live stream (1 N) follows at 1 kHz.
  for (int i = 0; i < 200; ++i) stream.push_back({0.1005 + i * 1e-3, 2.0});
  for (int i = 0; i < 200; ++i) stream.push_back({0.5 + i * 2e-6, 3.0});
  for (int i = 0; i < 100; ++i) stream.push_back({0.5015 + i * 1e-3, 1.0});
  const std::vector<double> held = Relay(guard, stream, 0.7, &master);

  // Live after five messages at the stream's rate: the first four are held back.
  EXPECT_EQ(held[103], 0.0);
  EXPECT_EQ(held[105], 2.0);
  // The last good wrench arrived at 0.2995 s; the master is zeroed within 10 ms + a timer tick.
  EXPECT_EQ(held[299], 2.0);
  for (int ms = 311; ms < 500; ++ms) EXPECT_EQ(held[ms], 0.0) << ms;
  // No 3 N from the burst ever reaches the master; the fresh stream does, five messages in.
  for (double f : held) EXPECT_NE(f, 3.0);
  EXPECT_EQ(held[504], 0.0);
  EXPECT_EQ(held[506], 1.0);
  // The stream ends at 0.6005 s on 1 N: zeroed again by 0.611 s.
  EXPECT_EQ(held[611], 0.0);
  EXPECT_EQ(guard.zeros(), 2u);
  EXPECT_EQ(guard.dropped(), 4u + 200u + 4u);
}

TEST(LinkGuardTest, AStreamThatEndsOnZeroGetsNoSecondZero) {
  LinkGuard guard;
  Master master;
  std::vector<std::pair<double, double>> stream;
  for (int i = 0; i < 50; ++i) stream.push_back({0.0105 + i * 1e-3, i < 49 ? 1.5 : 0.0});
  Relay(guard, stream, 0.5, &master);
  EXPECT_EQ(master.applied, 0.0);
  EXPECT_EQ(master.messages, 50 - 4);  // the node's own zero ended it; the guard adds none
  EXPECT_EQ(guard.zeros(), 0u);
  EXPECT_FALSE(guard.live());
}

TEST(LinkGuardTest, AStutterSlowerThanTheRateIsNotAFreshStream) {
  LinkGuard guard;
  // Messages 8 ms apart (each within the silence, slower than the rate) never make it live.
  int forwarded = 0;
  for (int i = 0; i < 100; ++i) forwarded += guard.OnMessage(i * 0.008, false);
  EXPECT_EQ(forwarded, 0);
  EXPECT_FALSE(guard.live());
}

}  // namespace
}  // namespace keepout
