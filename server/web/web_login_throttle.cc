#include "web/web_login_throttle.h"

#include <algorithm>

namespace mocapnoise::server::web {

std::chrono::milliseconds LoginThrottle::Backoff(int failures) {
  if (failures <= kFreeFailures) return std::chrono::milliseconds(0);
  const int doublings = std::min(failures - kFreeFailures - 1, 30);  // 2^30 s: past any cap
  return std::min<std::chrono::milliseconds>(kFirstBackoff * (int64_t{1} << doublings),
                                             kMaxBackoff);
}

std::chrono::milliseconds LoginThrottle::Wait(const std::string& address, Clock::time_point now) {
  std::lock_guard lock(mu_);
  const auto it = entries_.find(address);
  if (it == entries_.end()) return std::chrono::milliseconds(0);
  const auto until = it->second.last_failure + Backoff(it->second.failures);
  if (now >= until) return std::chrono::milliseconds(0);
  // Rounded up: a client that waits what it is told is let in.
  return std::chrono::ceil<std::chrono::milliseconds>(until - now);
}

int LoginThrottle::Failed(const std::string& address, Clock::time_point now) {
  std::lock_guard lock(mu_);
  auto it = entries_.find(address);
  if (it != entries_.end() && now - it->second.last_failure > kForget) {
    entries_.erase(it);
    it = entries_.end();
  }
  if (it == entries_.end()) {
    if (entries_.size() >= kMaxAddresses) {
      std::erase_if(entries_, [&](const auto& e) { return now - e.second.last_failure > kForget; });
    }
    if (entries_.size() >= kMaxAddresses) {
      entries_.erase(std::min_element(entries_.begin(), entries_.end(), [](auto& a, auto& b) {
        return a.second.last_failure < b.second.last_failure;
      }));
    }
    it = entries_.emplace(address, Entry{}).first;
  }
  Entry& e = it->second;
  ++e.failures;
  e.last_failure = now;
  e.throttle_logged = false;
  return e.failures;
}

void LoginThrottle::Succeeded(const std::string& address) {
  std::lock_guard lock(mu_);
  entries_.erase(address);
}

bool LoginThrottle::FirstThrottled(const std::string& address) {
  std::lock_guard lock(mu_);
  const auto it = entries_.find(address);
  if (it == entries_.end() || it->second.throttle_logged) return false;
  it->second.throttle_logged = true;
  return true;
}

bool LoginLogBudget::Allow(Clock::time_point now, int* skipped) {
  std::lock_guard lock(mu_);
  if (!started_ || now - window_start_ >= kWindow) {
    started_ = true;
    window_start_ = now;
    lines_ = 0;
  }
  if (lines_ >= kLines) {
    ++skipped_;
    return false;
  }
  ++lines_;
  *skipped = skipped_;
  skipped_ = 0;
  return true;
}

}  // namespace mocapnoise::server::web
