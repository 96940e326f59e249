// ConnectionWatch (server/web/web_connections.h) on real loopback sockets: a connection of the
// watched port that waits for its headers longer than the deadline is shut down, one whose
// request is being served is not, and closed ones are forgotten.
#include "web/web_connections.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <string>

namespace mocapnoise::server::web {
namespace {

using std::chrono::seconds;

// A listening socket on 127.0.0.1 and its port.
int Listen(int* port) {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  EXPECT_EQ(listen(s, 8), 0);
  socklen_t len = sizeof a;
  getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
  *port = ntohs(a.sin_port);
  return s;
}

// A client connected to `port`, its local port in `*client_port`.
int Connect(int port, int* client_port) {
  const int c = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<uint16_t>(port));
  EXPECT_EQ(connect(c, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  socklen_t len = sizeof a;
  getsockname(c, reinterpret_cast<sockaddr*>(&a), &len);
  *client_port = ntohs(a.sin_port);
  return c;
}

// True when the server side shut the connection down: the client reads end of file.
bool ShutDown(int client) {
  timeval tv{0, 200000};
  setsockopt(client, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  char b = 0;
  return recv(client, &b, 1, 0) == 0;
}

TEST(ConnectionWatch, CutsOnlyConnectionsWaitingForHeadersPastTheDeadline) {
  int port = 0, slow_port = 0, busy_port = 0;
  const int listener = Listen(&port);
  const int slow = Connect(port, &slow_port), busy = Connect(port, &busy_port);
  const int slow_served = accept(listener, nullptr, nullptr);
  const int busy_served = accept(listener, nullptr, nullptr);
  ConnectionWatch watch(port, seconds(5));
  const auto t0 = ConnectionWatch::Clock::now();
  watch.Scan(t0);                                // both registered, waiting for headers since t0
  watch.RequestStarted("127.0.0.1", busy_port);  // its headers are read: being served
  watch.Scan(t0 + seconds(4));
  EXPECT_EQ(watch.Cut(), 0) << "within the deadline";
  EXPECT_FALSE(ShutDown(slow));
  watch.Scan(t0 + seconds(6));
  EXPECT_EQ(watch.Cut(), 1);
  EXPECT_TRUE(ShutDown(slow)) << "waited 6 s for its headers";
  EXPECT_FALSE(ShutDown(busy)) << "a request being served is not cut";
  // Its reply written, the busy one waits for the next request's headers from then on.
  watch.RequestDone("127.0.0.1", busy_port);
  watch.Scan(ConnectionWatch::Clock::now() + seconds(4));
  EXPECT_FALSE(ShutDown(busy));
  watch.Scan(ConnectionWatch::Clock::now() + seconds(6));
  EXPECT_TRUE(ShutDown(busy));
  EXPECT_EQ(watch.Cut(), 2);
  for (int fd : {slow, busy, slow_served, busy_served, listener}) close(fd);
  watch.Scan(ConnectionWatch::Clock::now() + seconds(60));
  EXPECT_EQ(watch.Cut(), 2) << "closed connections are forgotten";
}

}  // namespace
}  // namespace mocapnoise::server::web
