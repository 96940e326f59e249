#pragma once
// What the service's handlers and reactors share: checks of ids, labels and rooms, store
// errors as status codes (error_status.h), and references to a reactor from the hub's or the
// timer's thread.

#include <fcntl.h>
#include <google/protobuf/map.h>
#include <grpcpp/grpcpp.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "auth.h"
#include "error_status.h"
#include "jobs.h"
#include "mocapnoise/report/escape.h"
#include "store/job_store.h"

namespace mocapnoise::server {

using grpc::Status;
using grpc::StatusCode;

inline std::string UploadKey(const std::string& room, const std::string& upload_id) {
  return room + "/" + upload_id;
}

inline bool ValidId(const std::string& id) {
  if (id.empty() || id.size() > 128) return false;
  for (char c : id) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') return false;
  }
  return true;
}

inline std::map<std::string, std::string> Labels(
    const google::protobuf::Map<std::string, std::string>& m) {
  return {m.begin(), m.end()};
}

// A client's string quoted in an error message: cut to 64 bytes (at a UTF-8 character's start),
// so that a huge name cannot make the status (sent as trailing metadata) larger than a client
// accepts. Not escaped: a message is escaped once, where it is output (the CLI, the server's
// log), as file names in messages are; escaping here too showed "a\\tb" for a name "a<TAB>b".
inline std::string Shown(const std::string& s) {
  constexpr size_t kShownBytes = 64;
  if (s.size() <= kShownBytes) return s;
  size_t cut = kShownBytes;
  while (cut > 0 && (static_cast<unsigned char>(s[cut]) & 0xc0) == 0x80) --cut;
  return s.substr(0, cut) + "... (" + std::to_string(s.size()) + " bytes)";
}

inline Status CheckLabels(const std::map<std::string, std::string>& labels) {
  if (labels.size() > 64) return {StatusCode::INVALID_ARGUMENT, "at most 64 labels"};
  for (const auto& [k, v] : labels) {
    if (k.empty() || k.size() > 64 || k.find('=') != std::string::npos || v.size() > 256) {
      return {StatusCode::INVALID_ARGUMENT,
              "label '" + Shown(k) + "': keys are 1-64 characters without '=', values at most 256"};
    }
  }
  return Status::OK;
}

// "key=value" strings that select jobs (a study's, a baseline's members), at most `max`, each
// key once; INVALID_ARGUMENT naming the one that is wrong.
template <typename Strings>
Status ParseSelectingLabels(const Strings& given, int max,
                            std::vector<std::pair<std::string, std::string>>* labels) {
  if (static_cast<int>(given.size()) > max) {
    return {StatusCode::INVALID_ARGUMENT, "at most " + std::to_string(max) +
                                              " labels select jobs, got " +
                                              std::to_string(given.size())};
  }
  std::map<std::string, std::string> seen;
  for (const std::string& kv : given) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0 || eq > 64 || kv.size() - eq - 1 > 256) {
      return {StatusCode::INVALID_ARGUMENT,
              "labels: '" + Shown(kv) +
                  "' is not key=value (keys 1-64 characters without '=', values at most 256)"};
    }
    std::string key = kv.substr(0, eq), value = kv.substr(eq + 1);
    if (!seen.emplace(key, value).second) {
      return {StatusCode::INVALID_ARGUMENT, "labels: key '" + Shown(key) + "' is given twice"};
    }
    labels->emplace_back(std::move(key), std::move(value));
  }
  return Status::OK;
}

// The room a create call acts for: the token's room, or (admin / auth off) the one asked for.
inline Status RoomFor(const Identity& id, const std::string& asked, std::string* room) {
  if (!asked.empty() && !ValidId(asked)) {
    return {StatusCode::INVALID_ARGUMENT, "room must be 1-128 characters of [A-Za-z0-9_-], got " +
                                              std::to_string(asked.size()) + " bytes"};
  }
  if (!id.authenticated) {
    *room = asked.empty() ? "default" : asked;
    return Status::OK;
  }
  if (asked.empty() || asked == id.room) {
    *room = id.room;
    return Status::OK;
  }
  if (id.admin) {
    *room = asked;
    return Status::OK;
  }
  return {StatusCode::PERMISSION_DENIED,
          "this token belongs to room '" + id.room + "' and cannot act for room '" + asked + "'"};
}

// A reactor as seen from another thread (the event hub, the timer) without keeping it alive:
// the reactor clears it in OnDone, after which calls fall on the floor.
template <typename Reactor>
class ReactorRef {
 public:
  explicit ReactorRef(Reactor* r) : reactor_(r) {}
  template <typename F>
  void With(F f) {
    std::lock_guard lock(mu_);
    if (reactor_) f(*reactor_);
  }
  void Clear() {
    std::lock_guard lock(mu_);
    reactor_ = nullptr;
  }

 private:
  std::mutex mu_;
  Reactor* reactor_;
};

// Asks the reactor (OnIdleCheck, on the timer thread) whether it has gone idle, once
// `timeout` after its last message, never in the past (a call whose disk task runs long is
// not idle and is asked again later).
template <typename Reactor>
void ScheduleIdleCheck(Timer& timer, const std::shared_ptr<ReactorRef<Reactor>>& ref,
                       std::chrono::steady_clock::time_point last_message,
                       std::chrono::milliseconds timeout) {
  std::weak_ptr<ReactorRef<Reactor>> weak = ref;
  const auto when = std::max(last_message + timeout,
                             std::chrono::steady_clock::now() + std::chrono::milliseconds(100));
  timer.RunAt(when, [weak] {
    if (auto l = weak.lock()) l->With([](Reactor& r) { r.OnIdleCheck(); });
  });
}

// The start of an idle call's DEADLINE_EXCEEDED message.
inline std::string IdleMessage(std::chrono::milliseconds timeout) {
  std::ostringstream seconds;  // "60", "0.5": not to_string's "60.000000"
  seconds << static_cast<double>(timeout.count()) / 1000.0;
  return "no new data for " + seconds.str() + " s (--idle-timeout-s)";
}

// Links a watching reactor to the event hub (which keeps weak references).
template <typename Reactor>
class Link final : public JobListener, public ReactorRef<Reactor> {
 public:
  using ReactorRef<Reactor>::ReactorRef;
  void Notify() override {
    this->With([](Reactor& r) { r.OnChanged(false); });
  }
  void Timeout() {
    this->With([](Reactor& r) { r.OnChanged(true); });
  }
};

// A spool file that cannot be opened: the path and the reason go to the log, the client gets
// no server paths.
template <typename Open>
Status OpenSpool(Open open, const char* what) {
  try {
    open();
    return Status::OK;
  } catch (const std::system_error& e) {
    spdlog::error("{}: {}", what, e.what());
    return {StatusCode::UNAVAILABLE,
            std::string("the server cannot open a spool file for this ") + what + "; retry later"};
  }
}

// Runs a unary handler's body on gRPC's thread: an exception becomes the caller's status
// (StatusFor: a store failure UNAVAILABLE or RESOURCE_EXHAUSTED, a bug INTERNAL) instead of
// escaping into gRPC.
template <typename Body>
grpc::ServerUnaryReactor* Answer(grpc::CallbackServerContext* ctx, Body body) {
  auto* r = ctx->DefaultReactor();
  Status st;
  try {
    st = body();
  } catch (const StoreError& e) {
    spdlog::warn("store: {}", e.what());
    st = StatusFor(e);
  } catch (const std::exception& e) {
    spdlog::error("handler: {}", report::Escaped(e.what()));
    st = StatusFor(e);
  }
  r->Finish(st);
  return r;
}

}  // namespace mocapnoise::server
