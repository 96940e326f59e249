#include "web/web_connections.h"

#include <netdb.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>

#include <filesystem>
#include <optional>
#include <system_error>

namespace mocapnoise::server::web {

namespace {

// "ADDR PORT" of the peer of socket `fd` when it is a connection to local port `port`, as
// httplib names it (getnameinfo, numeric: Request::remote_addr and remote_port).
std::optional<std::string> PeerOnPort(int fd, int port) {
  sockaddr_storage local{};
  socklen_t len = sizeof local;
  if (getsockname(fd, reinterpret_cast<sockaddr*>(&local), &len) != 0) return std::nullopt;
  if (local.ss_family != AF_INET && local.ss_family != AF_INET6) return std::nullopt;
  char host[NI_MAXHOST], serv[NI_MAXSERV];
  if (getnameinfo(reinterpret_cast<sockaddr*>(&local), len, nullptr, 0, serv, sizeof serv,
                  NI_NUMERICSERV) != 0 ||
      std::atoi(serv) != port) {
    return std::nullopt;
  }
  sockaddr_storage peer{};
  len = sizeof peer;
  if (getpeername(fd, reinterpret_cast<sockaddr*>(&peer), &len) != 0) return std::nullopt;
  if (getnameinfo(reinterpret_cast<sockaddr*>(&peer), len, host, sizeof host, serv, sizeof serv,
                  NI_NUMERICHOST | NI_NUMERICSERV) != 0) {
    return std::nullopt;
  }
  return std::string(host) + " " + serv;
}

std::string Key(const std::string& addr, int port) { return addr + " " + std::to_string(port); }

}  // namespace

ConnectionWatch::ConnectionWatch(int port, std::chrono::milliseconds deadline)
    : port_(port), deadline_(deadline), thread_([this] { Run(); }) {}

ConnectionWatch::~ConnectionWatch() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void ConnectionWatch::RequestStarted(const std::string& addr, int port) {
  std::lock_guard lock(mu_);
  auto [it, added] = by_peer_.try_emplace(Key(addr, port));
  if (added) it->second.waiting_since = Clock::now();
  it->second.busy = true;
}

void ConnectionWatch::RequestDone(const std::string& addr, int port) {
  std::lock_guard lock(mu_);
  auto it = by_peer_.find(Key(addr, port));
  if (it == by_peer_.end()) return;
  it->second.busy = false;
  it->second.waiting_since = Clock::now();
}

int ConnectionWatch::Cut() const {
  std::lock_guard lock(mu_);
  return cut_;
}

void ConnectionWatch::Scan(Clock::time_point now) {
  std::map<std::string, int> open;  // peer -> descriptor
  std::error_code ec;
  for (std::filesystem::directory_iterator it("/proc/self/fd", ec), end; !ec && it != end;
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    char* rest = nullptr;
    const long fd = std::strtol(name.c_str(), &rest, 10);
    if (rest == name.c_str() || *rest != '\0') continue;
    if (std::optional<std::string> peer = PeerOnPort(static_cast<int>(fd), port_)) {
      open[*peer] = static_cast<int>(fd);
    }
  }
  if (ec) return;  // no /proc: nothing is watched (the read timeouts still hold)
  std::lock_guard lock(mu_);
  for (auto it = by_peer_.begin(); it != by_peer_.end();) {
    auto found = open.find(it->first);
    if (found == open.end()) {
      // Closed, or made by a request whose connection the scan has not seen yet (kept a
      // minute at most: a client gone before its reply has no RequestDone).
      const bool unseen = it->second.fd < 0 && it->second.busy &&
                          now - it->second.waiting_since < std::chrono::minutes(1);
      it = unseen ? std::next(it) : by_peer_.erase(it);
      continue;
    }
    it->second.fd = found->second;
    open.erase(found);
    const Connection c = it->second;
    // Checked again just before: the descriptor is still this peer's connection.
    if (!c.cut && !c.busy && now - c.waiting_since > deadline_ &&
        PeerOnPort(c.fd, port_) == std::optional<std::string>(it->first)) {
      shutdown(c.fd, SHUT_RDWR);
      it->second.cut = true;  // kept until httplib closes the descriptor: cut once
      ++cut_;
      // One line per 10 s at most: a flood of slow clients does not flood the log.
      if (now - last_log_ >= std::chrono::seconds(10)) {
        spdlog::warn(
            "web: closed the connection from {}: no complete request within {} ms (too slow "
            "headers, or idle){}",
            it->first, deadline_.count(),
            unlogged_ ? " (" + std::to_string(unlogged_) + " more closed before, not logged)"
                      : std::string());
        last_log_ = now;
        unlogged_ = 0;
      } else {
        ++unlogged_;
      }
    }
    ++it;
  }
  for (const auto& [peer, fd] : open) by_peer_[peer] = Connection{fd, false, false, now};
}

void ConnectionWatch::Run() {
  std::unique_lock lock(mu_);
  while (!stop_) {
    wake_.wait_for(lock, std::chrono::milliseconds(250));
    if (stop_) break;
    lock.unlock();
    Scan(Clock::now());
    lock.lock();
  }
}

}  // namespace mocapnoise::server::web
