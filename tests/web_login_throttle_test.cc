// The per-address backoff on failed web logins (server/web/web_login_throttle.h), on a clock of
// its own: free failures, then a doubling wait with a cap, other addresses untouched, a success
// or a quiet quarter hour starting afresh, and a bounded table.

#include "web/web_login_throttle.h"

#include <gtest/gtest.h>

#include <map>
#include <random>
#include <string>

namespace mocapnoise::server::web {
namespace {

using std::chrono::milliseconds;
using T = LoginThrottle;

TEST(LoginThrottle, BackoffIsFreeThenDoublesUpToTheCap) {
  for (int n = 0; n <= T::kFreeFailures; ++n) EXPECT_EQ(T::Backoff(n), milliseconds(0)) << n;
  milliseconds previous = T::kFirstBackoff;
  EXPECT_EQ(T::Backoff(T::kFreeFailures + 1), T::kFirstBackoff);
  for (int n = T::kFreeFailures + 2; n < 200; ++n) {
    const milliseconds b = T::Backoff(n);
    EXPECT_EQ(b, std::min(previous * 2, T::kMaxBackoff)) << n;
    previous = b;
  }
  EXPECT_EQ(T::Backoff(1 << 30), T::kMaxBackoff);
}

// Many random schedules of failures from a few addresses: an address waits exactly the backoff
// of its own failures in a row since its last one, whatever the others do.
TEST(LoginThrottle, EachAddressWaitsItsOwnBackoffForManySeeds) {
  for (unsigned seed = 1; seed <= 200; ++seed) {
    std::mt19937 rng(seed);
    LoginThrottle throttle;
    const std::string addresses[] = {"127.0.0.1", "10.0.0.7", "::1"};
    std::map<std::string, std::pair<int, T::Clock::time_point>> truth;
    T::Clock::time_point now{};
    for (int step = 0; step < 60; ++step) {
      now += milliseconds(rng() % 5000);
      const std::string& a = addresses[rng() % 3];
      const auto wait = throttle.Wait(a, now);
      auto& [failures, last] = truth[a];
      const auto until = last + T::Backoff(failures);
      EXPECT_EQ(wait, now < until ? std::chrono::ceil<milliseconds>(until - now) : milliseconds(0))
          << "seed " << seed << " step " << step;
      if (wait.count() > 0) continue;  // refused unread: no failure counted
      if (rng() % 6 == 0) {
        throttle.Succeeded(a);
        failures = 0;
      } else {
        EXPECT_EQ(throttle.Failed(a, now), ++failures);
        last = now;
      }
    }
  }
}

TEST(LoginThrottle, QuietForAQuarterHourStartsAfresh) {
  LoginThrottle throttle;
  T::Clock::time_point now{};
  for (int k = 0; k < 10; ++k) throttle.Failed("a", now);
  EXPECT_EQ(throttle.Wait("a", now), T::Backoff(10));
  now += T::kForget + milliseconds(1);
  EXPECT_EQ(throttle.Wait("a", now), milliseconds(0));
  EXPECT_EQ(throttle.Failed("a", now), 1);
}

TEST(LoginThrottle, LogsOneThrottledTryPerBackoff) {
  LoginThrottle throttle;
  EXPECT_FALSE(throttle.FirstThrottled("a"));  // never failed
  throttle.Failed("a", {});
  EXPECT_TRUE(throttle.FirstThrottled("a"));
  EXPECT_FALSE(throttle.FirstThrottled("a"));
  throttle.Failed("a", {});
  EXPECT_TRUE(throttle.FirstThrottled("a"));
}

TEST(LoginThrottle, TheTableStaysBoundedAndDropsTheOldestFailure) {
  LoginThrottle throttle;
  T::Clock::time_point now{};
  for (int k = 0; k < 5; ++k) throttle.Failed("old", now);
  for (size_t k = 0; k < T::kMaxAddresses; ++k) {
    now += milliseconds(1);
    throttle.Failed("10.1." + std::to_string(k), now);
  }
  // "old" had the oldest failure: forgotten to make room; the newest are all remembered.
  EXPECT_EQ(throttle.Failed("old", now), 1);
  EXPECT_EQ(throttle.Failed("10.1." + std::to_string(T::kMaxAddresses - 1), now), 2);
}

// At most kLines refused logins logged a minute, whatever the addresses; the next line logged
// says how many were left out, and every refusal is either logged or counted as left out.
TEST(LoginLogBudget, LogsAtMostTheBudgetAWindowAndCountsTheRestForManySeeds) {
  using B = LoginLogBudget;
  for (unsigned seed = 1; seed <= 100; ++seed) {
    std::mt19937 rng(seed);
    B budget;
    B::Clock::time_point now{}, window{};
    int in_window = 0, refusals = 0, logged = 0, reported_skipped = 0;
    for (int step = 0; step < 500; ++step) {
      now += milliseconds(rng() % 2000);
      if (step == 0 || now - window >= B::kWindow) {
        window = now;
        in_window = 0;
      }
      ++refusals;
      int skipped = -1;
      if (budget.Allow(now, &skipped)) {
        ++logged;
        ++in_window;
        reported_skipped += skipped;
        EXPECT_LE(in_window, B::kLines) << "seed " << seed;
      }
    }
    int skipped = 0;
    now += B::kWindow;
    ASSERT_TRUE(budget.Allow(now, &skipped));
    EXPECT_EQ(logged + reported_skipped + skipped, refusals) << "seed " << seed;
  }
  B budget;
  int skipped = -1;
  for (int k = 0; k < B::kLines; ++k) EXPECT_TRUE(budget.Allow({}, &skipped));
  EXPECT_EQ(skipped, 0);
  EXPECT_FALSE(budget.Allow({}, &skipped));
  EXPECT_FALSE(budget.Allow(B::Clock::time_point{} + B::kWindow - milliseconds(1), &skipped));
  EXPECT_TRUE(budget.Allow(B::Clock::time_point{} + B::kWindow, &skipped));
  EXPECT_EQ(skipped, 2);
}

}  // namespace
}  // namespace mocapnoise::server::web
