#pragma once
// A fixed set of threads running posted tasks in order of posting. Uploads hash, write and
// fsync here instead of on gRPC's callback threads, so status queries never queue behind
// disk work.

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace mocapnoise::server {

class Executor {
 public:
  explicit Executor(int threads);
  // Runs what is still queued, then joins.
  ~Executor();
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;

  void Post(std::function<void()> task);

 private:
  void Loop();
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> tasks_;
  bool stop_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace mocapnoise::server
