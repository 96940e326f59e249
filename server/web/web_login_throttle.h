#pragma once
// A per-address backoff on failed logins (POST /login and unknown Bearer tokens): the first
// kFreeFailures failures in a row from an address cost nothing, each further one doubles the
// wait before that address may try again (1 s, 2 s, 4 s ... at most kMaxBackoff), and a
// success ends it. A throttled try is refused at once with 429 and Retry-After, not held
// open: a sleeping handler would tie up the server's threads for everyone. Other addresses,
// and sessions already logged in, are never slowed. Thread-safe.

#include <chrono>
#include <cstddef>
#include <map>
#include <mutex>
#include <string>

namespace mocapnoise::server::web {

class LoginThrottle {
 public:
  using Clock = std::chrono::steady_clock;
  static constexpr int kFreeFailures = 3;
  static constexpr std::chrono::milliseconds kFirstBackoff{1000};
  static constexpr std::chrono::milliseconds kMaxBackoff{60000};
  // An address's failures are forgotten this long after its last one.
  static constexpr std::chrono::minutes kForget{15};
  // At most this many addresses are remembered (the oldest failure is dropped first), so a
  // flood of addresses cannot grow the table without bound.
  static constexpr size_t kMaxAddresses = 4096;

  // The wait after `failures` failures in a row: 0 up to kFreeFailures, then doubling.
  static std::chrono::milliseconds Backoff(int failures);

  // How long `address` must still wait before a try is looked at (0: it may try now).
  std::chrono::milliseconds Wait(const std::string& address, Clock::time_point now);
  // A failed try: the failures in a row from `address` now.
  int Failed(const std::string& address, Clock::time_point now);
  // A successful login: the address starts afresh.
  void Succeeded(const std::string& address);
  // True once per backoff (the first throttled try after a failure), so that a client
  // hammering the port logs one line per backoff, not one per request.
  bool FirstThrottled(const std::string& address);

 private:
  struct Entry {
    int failures = 0;
    Clock::time_point last_failure;
    bool throttle_logged = false;
  };
  std::mutex mu_;
  std::map<std::string, Entry> entries_;
};

// How many refused logins are logged, over all addresses: at most kLines in any kWindow, so that
// tries from many addresses (each within its own free failures) cannot flood the log. A line
// logged after some were left out says how many (Allow's `*skipped`). Thread-safe.
class LoginLogBudget {
 public:
  using Clock = LoginThrottle::Clock;
  static constexpr int kLines = 20;
  static constexpr std::chrono::seconds kWindow{60};

  // True when a line may be logged now; then `*skipped` is the number left out since the last.
  bool Allow(Clock::time_point now, int* skipped);

 private:
  std::mutex mu_;
  Clock::time_point window_start_{};
  int lines_ = 0;
  int skipped_ = 0;
  bool started_ = false;
};

}  // namespace mocapnoise::server::web
