#include "util/parallel.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <thread>
#include <vector>

namespace mocapnoise {

namespace {
// The most hardware threads a budget of 0 takes (a larger machine still gets this many).
constexpr unsigned kMaxHardwareThreads = 64;
}  // namespace

int ResolveThreads(int requested) {
  if (requested > 0) return requested;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw ? static_cast<int>(std::min(hw, kMaxHardwareThreads)) : 1;
}

}  // namespace mocapnoise

namespace mocapnoise::util {

void ParallelFor(size_t tasks, int threads, const std::function<void(size_t)>& task) {
  std::vector<std::exception_ptr> errors(tasks);
  std::atomic<size_t> next{0};
  auto worker = [&] {
    for (size_t i; (i = next++) < tasks;) {
      try {
        task(i);
      } catch (...) {
        errors[i] = std::current_exception();
        next = tasks;  // stop handing out work
      }
    }
  };
  const size_t helpers = std::min(tasks, static_cast<size_t>(std::max(threads, 1))) - (tasks > 0);
  std::vector<std::thread> pool;
  pool.reserve(helpers);
  for (size_t t = 0; t < helpers; ++t) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  for (auto& e : errors) {
    if (e) std::rethrow_exception(e);
  }
}

}  // namespace mocapnoise::util
