#pragma once
// A deadline for the request line and headers of the web port's connections. cpp-httplib 0.11
// times out each read (5 s) but not the whole header block: a client sending one header line
// every 2 s (slowloris) held one of its threads for good. This watch finds the port's
// connections (the sockets of this process whose local port is the web port, by
// /proc/self/fd: httplib does not hand them out), learns from the server's hooks when a request
// is being served (headers read: RequestStarted; reply written: RequestDone), and shuts down
// (shutdown(2), not close: httplib still owns the descriptor) a connection that has spent
// longer than `deadline` waiting for a request's headers, the keep-alive wait included. A
// request being served (a long upload, a slow download) is never cut. Linux only.

#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <string>
#include <thread>

namespace mocapnoise::server::web {

class ConnectionWatch {
 public:
  using Clock = std::chrono::steady_clock;
  ConnectionWatch(int port, std::chrono::milliseconds deadline);
  ~ConnectionWatch();
  ConnectionWatch(const ConnectionWatch&) = delete;
  ConnectionWatch& operator=(const ConnectionWatch&) = delete;

  // The headers of a request from `addr`:`port` are read; its reply is being made.
  void RequestStarted(const std::string& addr, int port);
  // Its reply is written: the connection waits for the next request's headers again.
  void RequestDone(const std::string& addr, int port);
  // Connections shut down for being too slow so far (for the log and the tests).
  int Cut() const;
  // One pass: new connections registered, closed ones forgotten, overdue ones shut down
  // (run every 250 ms by the watch's thread; public for the tests).
  void Scan(Clock::time_point now);

 private:
  struct Connection {
    int fd = -1;
    bool busy = false;
    bool cut = false;                 // shut down, its descriptor not yet closed by httplib
    Clock::time_point waiting_since;  // for headers, since accept or the last reply
  };
  void Run();

  const int port_;
  const std::chrono::milliseconds deadline_;
  mutable std::mutex mu_;
  std::condition_variable wake_;
  bool stop_ = false;
  int cut_ = 0;
  Clock::time_point last_log_;                 // of the last "closed the connection" line
  int unlogged_ = 0;                           // cut since then, not logged
  std::map<std::string, Connection> by_peer_;  // "addr port"
  std::thread thread_;
};

}  // namespace mocapnoise::server::web
