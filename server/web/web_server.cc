#include "web/web_server.h"

#include <httplib.h>
#include <spdlog/spdlog.h>

#include <nlohmann/json.hpp>
#include <regex>
#include <string_view>

#include "mocapnoise/error.h"
#include "mocapnoise/report/escape.h"
#include "web/web_assets.h"
#include "web/web_auth.h"
#include "web/web_compress.h"
#include "web/web_connections.h"
#include "web/web_error_page.h"
#include "web/web_headers.h"
#include "web/web_jobs_api.h"
#include "web/web_login_throttle.h"
#include "web/web_query.h"
#include "web/web_session.h"
#include "web/web_study.h"
#include "web/web_upload.h"

namespace mocapnoise::server::web {

namespace {

using nlohmann::json;

// The pages: one HTML shell each; their scripts fetch the data (web_jobs_api.h).
constexpr std::pair<const char*, const char*> kPages[] = {
    {"/", "rooms.html"},      {"/jobs", "jobs.html"},     {R"(/jobs/(\d+))", "job.html"},
    {"/login", "login.html"}, {"/upload", "upload.html"}, {"/studies", "study.html"},
};

// Connections served at once (one thread each), the idle time after which a keep-alive
// connection is closed and the longest wait for any read or write of a request.
constexpr size_t kWebThreads = 64;
constexpr std::chrono::seconds kKeepAliveTimeout{2};
constexpr std::chrono::seconds kReadTimeout{5};
// The longest a connection may wait for a whole request line and headers, since its accept or
// its last reply (web_connections.h): a client trickling header lines is cut after it.
constexpr std::chrono::seconds kHeaderDeadline{5};

std::unique_ptr<httplib::Server> MakeHttp(const WebOptions& o) {
  if (o.tls_cert.empty()) return std::make_unique<httplib::Server>();
  auto https = std::make_unique<httplib::SSLServer>(
      o.tls_cert.c_str(), o.tls_key.c_str(),
      o.tls_client_ca.empty() ? nullptr : o.tls_client_ca.c_str());
  if (!https->is_valid()) {
    throw ConfigError("web_listen: cannot use the TLS certificate " + o.tls_cert + " and key " +
                      o.tls_key +
                      (o.tls_client_ca.empty() ? "" : " and client CA " + o.tls_client_ca));
  }
  return https;
}

// `body` gzipped when the client takes gzip and it is worth it, as a content provider of known
// length so that httplib sends it as it is (web_compress.h: not its own Brotli). An error's
// short body goes as plain content, which the error handler below sees.
void Send(const httplib::Request& req, httplib::Response& res, std::string body,
          const std::string& type, const std::shared_ptr<const std::string>& gzipped = nullptr) {
  constexpr size_t kCompressFrom = 1024;
  if (res.status >= 400 || body.empty()) {
    res.set_content(body, type);
    return;
  }
  res.set_header("Vary", "Accept-Encoding");
  std::shared_ptr<const std::string> shared;
  if (body.size() >= kCompressFrom && AcceptsGzip(req.get_header_value("Accept-Encoding"))) {
    shared = gzipped ? gzipped : std::make_shared<const std::string>(Gzip(body));
    res.set_header("Content-Encoding", "gzip");
  } else {
    shared = std::make_shared<const std::string>(std::move(body));
  }
  res.set_content_provider(shared->size(), type,
                           [shared](size_t offset, size_t length, httplib::DataSink& sink) {
                             return sink.write(shared->data() + offset, length);
                           });
}

// `signed_in`: the caller's session is known good (an error page then offers no login).
void Write(const httplib::Request& req, httplib::Response& res, const Reply& reply,
           bool signed_in = false) {
  res.status = reply.status;
  if (reply.status >= 400 && !JsonErrors(req.path)) {  // a browser's page: an HTML error page
    const json body = json::parse(reply.body, nullptr, false);
    const std::string message =
        body.is_object() && body.contains("error") && body["error"].is_string()
            ? body["error"].get<std::string>()
            : reply.body;
    res.set_content(ErrorPage(reply.status, message, signed_in), "text/html; charset=utf-8");
    return;
  }
  if (!reply.attachment.empty()) {  // a name of digits, letters, '-' and '.': no quoting needed
    res.set_header("Content-Disposition", "attachment; filename=\"" + reply.attachment + "\"");
  }
  Send(req, res, reply.body, reply.content_type, reply.gzipped);
}

// The declared body size; 0 when absent or not a number (chunked bodies declare none).
uint64_t ContentLength(const httplib::Request& req) {
  const std::string v = req.get_header_value("Content-Length");
  char* end = nullptr;
  const unsigned long long n = std::strtoull(v.c_str(), &end, 10);
  return end && *end == '\0' ? n : 0;
}

// "localhost", "127.0.0.1" or "[::1]", with or without ":PORT" (RFC 7230 §5.4 Host).
// The first value of query parameter `name`, "" when absent (web_query.h: "label=k=v" keeps
// its key).
std::string Param(const httplib::Request& req, std::string_view name) {
  std::vector<std::string> v = QueryValues(req.target, name);
  return v.empty() ? "" : std::move(v.front());
}

int64_t IdOf(const httplib::Request& req) {
  try {
    return std::stoll(req.matches[1].str());
  } catch (const std::exception&) {
    return -1;  // out of range: an invalid id (JobsApi says so), not jobs/0
  }
}

}  // namespace

struct WebServer::Impl {
  Impl(const WebOptions& o, JobStore& store, JobEvents& events, WorkerPool& pool)
      : options(o),
        http(MakeHttp(o)),
        sessions(o.session_ttl),
        auth(o.tokens, sessions),
        jobs(store, events, pool),
        uploads(o.service ? std::make_unique<UploadForwarder>(o.service) : nullptr),
        studies(o.service ? std::make_unique<StudyForwarder>(o.service) : nullptr) {
    jobs.SetLiveFrames(o.live_frames);
  }

  RequestCredentials Credentials(const httplib::Request& req) const {
    RequestCredentials r;
    r.authorization = req.get_header_value("Authorization");
    r.cookie = req.get_header_value("Cookie");
    r.csrf = req.get_header_value("X-CSRF-Token");
    r.origin = req.get_header_value("Origin");
    r.host = req.get_header_value("Host");
    r.tls = !options.tls_cert.empty();
    r.changes_state = req.method != "GET" && req.method != "HEAD";
    return r;
  }

  // A refused login: counted, logged (what the client sent escaped; never the token; at most
  // LoginLogBudget's lines a minute) and, for an unknown token, one more failure of the
  // address's backoff.
  void LoginFailed(const httplib::Request& req, const char* via, const char* reason,
                   const std::string& why) {
    if (options.metrics) options.metrics->WebLoginFailed(via, reason);
    const bool guessed = std::string_view(reason) == "unknown_token";
    const int failures = guessed ? throttle.Failed(req.remote_addr, Now()) : 0;
    const auto wait = LoginThrottle::Backoff(failures);
    int skipped = 0;
    if (!log_budget.Allow(Now(), &skipped)) return;
    spdlog::warn(
        "web login refused ({}, {}) from {}: {}{}; User-Agent '{}'{}", via, reason,
        report::Escaped(req.remote_addr), report::Escaped(why),
        failures ? fmt::format(
                       " ({} in a row from this address{})", failures,
                       wait.count() ? fmt::format(", the next try waits {} ms", wait.count()) : "")
                 : "",
        report::Escaped(req.get_header_value("User-Agent").substr(0, 200)),
        skipped ? fmt::format(" ({} more refused logins not logged before this)", skipped) : "");
  }

  // 429 while the address's backoff runs, before its token is looked at; logged once a backoff.
  bool Throttled(const httplib::Request& req, httplib::Response& res, const char* via) {
    const auto wait = throttle.Wait(req.remote_addr, Now());
    if (wait.count() == 0) return false;
    if (options.metrics) options.metrics->WebLoginFailed(via, "throttled");
    if (int skipped = 0;
        throttle.FirstThrottled(req.remote_addr) && log_budget.Allow(Now(), &skipped)) {
      spdlog::warn(
          "web login refused ({}, throttled) from {}: too many unknown tokens, "
          "{} ms to wait; further tries are refused unlogged until then{}",
          via, report::Escaped(req.remote_addr), wait.count(),
          skipped ? fmt::format(" ({} more refused logins not logged before this)", skipped) : "");
    }
    const auto seconds = std::chrono::ceil<std::chrono::seconds>(wait).count();
    res.set_header("Retry-After", std::to_string(seconds));
    Write(req, res,
          ErrorReply(429, "too many unknown tokens from this address: try again in " +
                              std::to_string(seconds) + " s"));
    return true;
  }

  static LoginThrottle::Clock::time_point Now() { return LoginThrottle::Clock::now(); }

  // Runs `f(identity)` for an identified caller, else writes the refusal.
  template <typename F>
  void Authorized(const httplib::Request& req, httplib::Response& res, F f) {
    const bool bearer = !req.get_header_value("Authorization").empty();
    const Caller caller = auth.Identify(Credentials(req));
    // Only unknown tokens are slowed: a script with a valid token from an address that also
    // sent unknown ones (a colleague's typo on the same host) is let through.
    if (bearer && auth.enabled() && caller.status == 401 && Throttled(req, res, "bearer")) return;
    if (caller.status != 200) {
      if (bearer && caller.status == 401) LoginFailed(req, "bearer", "unknown_token", caller.why);
      Write(req, res, ErrorReply(caller.status, caller.why));
      return;
    }
    Write(req, res, f(caller), true);
  }

  Reply Login(const httplib::Request& req, httplib::Response& res) {
    if (!auth.enabled()) return Reply{200, json{{"authenticated", false}}.dump()};
    // A form on another site cannot send application/json without a CORS preflight, which
    // this server never grants: a cross-site login (login CSRF) fails here.
    // The origin first: a cross-site form (urlencoded) is cross_origin, not malformed.
    if (std::string why = CrossOriginRefusal(Credentials(req)); !why.empty()) {
      LoginFailed(req, "login", "cross_origin", why);
      return ErrorReply(403, why);
    }
    if (req.get_header_value("Content-Type").rfind("application/json", 0) != 0) {
      LoginFailed(req, "login", "malformed", "not application/json");
      return ErrorReply(415, "POST /login expects Content-Type: application/json");
    }
    json body = json::parse(req.body, nullptr, false);
    if (!body.is_object() || !body.contains("token") || !body["token"].is_string()) {
      LoginFailed(req, "login", "malformed", "not a JSON {\"token\"}");
      return ErrorReply(400, R"(POST /login expects {"token": "..."})");
    }
    const Identity* id = auth.Login(body["token"].get<std::string>());
    if (!id) {
      LoginFailed(req, "login", "unknown_token", "unknown token");
      return ErrorReply(401, "unknown token");
    }
    throttle.Succeeded(req.remote_addr);
    const std::string sid = sessions.Create(*id, body["token"].get<std::string>());
    std::string cookie =
        std::string(kSessionCookie) + "=" + sid +
        "; Path=/; HttpOnly; SameSite=Strict; Max-Age=" + std::to_string(sessions.ttl().count());
    if (!options.tls_cert.empty()) cookie += "; Secure";
    res.set_header("Set-Cookie", cookie);
    spdlog::info("web login: token '{}' of room {}", id->name, id->room);
    return Reply{200, json{{"authenticated", true}, {"room", id->room}}.dump()};
  }

  void LoginRoute(const httplib::Request& req, httplib::Response& res) {
    if (auth.enabled() && Throttled(req, res, "login")) return;
    Write(req, res, Login(req, res));
  }

  void Logout(const httplib::Request& req, httplib::Response& res) {
    Authorized(req, res, [&](const Caller&) {
      sessions.Remove(CookieValue(req.get_header_value("Cookie"), kSessionCookie));
      res.set_header("Set-Cookie", std::string(kSessionCookie) +
                                       "=; Path=/; HttpOnly; SameSite=Strict; Max-Age=0");
      return Reply{200, "{}"};
    });
  }

  // A request httplib would refuse with a bare 400 before routing, answered with its reason:
  // a POST with neither Content-Length nor Transfer-Encoding (curl -X POST) to a route that
  // needs no body, or a multipart body without its boundary. False: not such a request.
  bool BodylessOrMalformed(const httplib::Request& req, httplib::Response& res) {
    if (req.method != "POST") return false;
    const std::string type = req.get_header_value("Content-Type");
    if (type.rfind("multipart/form-data", 0) == 0 && type.find("boundary=") == std::string::npos) {
      if (req.path == "/login") LoginFailed(req, "login", "malformed", "multipart, no boundary");
      Write(req, res,
            ErrorReply(400, "a multipart/form-data body without its boundary cannot be read; " +
                                std::string(req.path == "/login"
                                                ? "POST /login expects application/json"
                                                : "this server takes JSON, and the file itself "
                                                  "as the body of /api/upload")));
      return true;
    }
    if (req.has_header("Content-Length") || req.has_header("Transfer-Encoding")) return false;
    // A cancel, a logout and a login without a body get the answer they would get with one.
    static const std::regex kCancel(R"(/api/jobs/(\d+)/cancel)");
    std::smatch m;
    if (std::regex_match(req.path, m, kCancel)) {
      int64_t id = -1;
      try {
        id = std::stoll(m[1].str());
      } catch (const std::exception&) {
        id = -1;  // out of range: an invalid id, as IdOf
      }
      Authorized(req, res, [&](const Caller& c) { return jobs.Cancel(c.identity, id); });
    } else if (req.path == "/logout") {
      Logout(req, res);
    } else if (req.path == "/login") {
      LoginRoute(req, res);
    } else if (req.path == "/api/upload") {
      Write(req, res,
            ErrorReply(411,
                       "POST /api/upload needs the file as its body, with Content-Length "
                       "or Transfer-Encoding: chunked"));
    } else {
      return false;
    }
    return true;
  }

  static Reply EmptyUpload() {
    return ErrorReply(400,
                      "the upload is empty: POST /api/upload takes the file's bytes as its body");
  }

  // The body is the file; what the gRPC header carries comes in the query.
  Reply Upload(const httplib::Request& req, const Caller& c, const httplib::ContentReader& reader) {
    if (!uploads) return ErrorReply(503, "uploads are not available on this server");
    UploadRequest u;
    u.token = c.token;
    u.room = Param(req, "room");
    u.file_name = Param(req, "file_name");
    u.request_id = Param(req, "request_id");
    u.fit = Param(req, "fit");
    u.size_bytes = ContentLength(req);
    // Too large is 413 (Payload Too Large), not the service's RESOURCE_EXHAUSTED (429, which
    // says "retry later"): known from Content-Length before any byte is read.
    if (u.size_bytes > options.max_upload_bytes) {
      return ErrorReply(413, "the file is " + std::to_string(u.size_bytes) +
                                 " bytes; this server accepts at most " +
                                 std::to_string(options.max_upload_bytes) + " (--max-upload-mb)");
    }
    if (req.has_header("Content-Length") && u.size_bytes == 0) return EmptyUpload();
    for (const std::string& kv : QueryValues(req.target, "label")) {
      const size_t eq = kv.find('=');
      if (eq == std::string::npos || eq == 0) return ErrorReply(400, "label must be key=value");
      u.labels[kv.substr(0, eq)] = kv.substr(eq + 1);
    }
    // A chunked body declares no length: counted as it comes, and 413 once over the limit.
    uint64_t received = 0;
    bool read_to_end = false;  // the body was read (not refused before), to its end
    const uint64_t limit = options.max_upload_bytes;
    Reply r = uploads->Upload(u, [&reader, &received, &read_to_end,
                                  limit](const std::function<bool(const char*, size_t)>& receive) {
      read_to_end = reader([&](const char* data, size_t n) {
        received += n;
        return received <= limit && receive(data, n);
      });
      return read_to_end;
    });
    // No byte at all: said as the web's, not the service's gRPC message (which names GetUpload).
    if (read_to_end && received == 0 && r.status != 200) return EmptyUpload();
    if (received > limit) {
      return ErrorReply(413, "the file is more than " + std::to_string(limit) +
                                 " bytes, the most this server accepts (--max-upload-mb)");
    }
    return r;
  }

  Reply Study(const httplib::Request& req, const Caller& c) {
    if (!studies) return ErrorReply(503, "studies are not available on this server");
    StudyRequest s;
    s.token = c.token;
    s.room = Param(req, "room");
    s.by = Param(req, "by");
    s.estimator = Param(req, "estimator");
    s.categorical = Param(req, "categorical") == "1";
    s.labels = QueryValues(req.target, "label");
    return studies->Compare(s);
  }

  // With the upload limit, so the upload page refuses a larger file before sending it.
  Reply Session(const Caller& c) const {
    const Identity& id = c.identity;
    return Reply{200,
                 json{{"authenticated", id.authenticated},
                      {"room", id.room},
                      {"name", id.name},
                      {"roles", {{"read", id.read}, {"submit", id.submit}, {"admin", id.admin}}},
                      {"csrf", c.csrf},
                      {"max_upload_bytes", options.max_upload_bytes}}
                     .dump()};
  }

  // The pages' HTML shells and their assets.
  void PageRoutes() {
    for (const auto& [path, file] : kPages) {
      http->Get(path, [this, file = file](const httplib::Request& req, httplib::Response& res) {
        // A job the caller cannot see (none, or another room's): the 404 page at once. Without
        // a session the page is sent and sends the browser to the login.
        if (std::string_view(file) == "job.html") {
          const Caller caller = auth.Identify(Credentials(req));
          if (caller.status == 200) {
            if (Reply r = jobs.Job(caller.identity, IdOf(req)); r.status == 404) {
              Write(req, res, r, true);
              return;
            }
          }
        }
        const Asset* a = FindAsset(file);
        Send(req, res, std::string(a->bytes), ContentType(file));
      });
    }
    http->Get(R"(/assets/([A-Za-z0-9_.-]+))",
              [](const httplib::Request& req, httplib::Response& res) {
                const std::string name = req.matches[1].str();
                const Asset* a = name.ends_with(".html") ? nullptr : FindAsset(name);
                if (!a) {
                  Write(req, res, ErrorReply(404, "there is no file " + req.path));
                  return;
                }
                Send(req, res, std::string(a->bytes), ContentType(name));
              });
  }

  // The login and the JSON API (web_jobs_api.h).
  void ApiRoutes() {
    http->Post("/login", [this](const httplib::Request& req, httplib::Response& res) {
      LoginRoute(req, res);
    });
    http->Post("/logout",
               [this](const httplib::Request& req, httplib::Response& res) { Logout(req, res); });
    http->Get("/api/session", [this](const httplib::Request& req, httplib::Response& res) {
      Authorized(req, res, [this](const Caller& c) { return Session(c); });
    });
    http->Get("/api/rooms", [this](const httplib::Request& req, httplib::Response& res) {
      Authorized(req, res, [this](const Caller& c) { return jobs.Rooms(c.identity); });
    });
    http->Get("/api/jobs", [this](const httplib::Request& req, httplib::Response& res) {
      Authorized(req, res, [&](const Caller& c) {
        int limit = 50;
        if (const std::vector<std::string> l = QueryValues(req.target, "limit"); !l.empty()) {
          try {
            limit = std::stoi(l.front());
          } catch (const std::exception&) {
            limit = -1;  // refused by List with the range
          }
        }
        int64_t before = 0;
        if (const std::string b = Param(req, "before"); !b.empty()) {
          try {
            before = std::stoll(b);
          } catch (const std::exception&) {
            before = -1;  // refused by List
          }
        }
        return jobs.List(c.identity, Param(req, "room"), Param(req, "state"), Param(req, "label"),
                         limit, before);
      });
    });
    http->Get(R"(/api/jobs/(\d+))", [this](const httplib::Request& req, httplib::Response& res) {
      Authorized(req, res, [&](const Caller& c) { return jobs.Job(c.identity, IdOf(req)); });
    });
    http->Get(
        R"(/api/jobs/(\d+)/result)", [this](const httplib::Request& req, httplib::Response& res) {
          Authorized(req, res, [&](const Caller& c) { return jobs.Result(c.identity, IdOf(req)); });
        });
    http->Get(R"(/api/jobs/(\d+)/result\.csv)",
              [this](const httplib::Request& req, httplib::Response& res) {
                Authorized(req, res, [&](const Caller& c) {
                  return jobs.Download(c.identity, IdOf(req), DownloadKind::kCsv);
                });
              });
    http->Get(R"(/api/jobs/(\d+)/plot\.svg)",
              [this](const httplib::Request& req, httplib::Response& res) {
                Authorized(req, res, [&](const Caller& c) {
                  return jobs.Download(c.identity, IdOf(req), DownloadKind::kSvg);
                });
              });
    http->Post(
        R"(/api/jobs/(\d+)/cancel)", [this](const httplib::Request& req, httplib::Response& res) {
          Authorized(req, res, [&](const Caller& c) { return jobs.Cancel(c.identity, IdOf(req)); });
        });
    http->Get("/api/study", [this](const httplib::Request& req, httplib::Response& res) {
      Authorized(req, res, [&](const Caller& c) { return Study(req, c); });
    });
    http->Post("/api/upload", [this](const httplib::Request& req, httplib::Response& res,
                                     const httplib::ContentReader& reader) {
      Authorized(req, res, [&](const Caller& c) { return Upload(req, c, reader); });
    });
  }

  void Routes() {
    httplib::Headers headers;
    for (const auto& [k, v] : SecurityHeaders(!options.tls_cert.empty())) headers.emplace(k, v);
    http->set_default_headers(headers);
    // A reply is written as headers, then body: with Nagle's algorithm the body waits for the
    // ACK of the headers, which the client delays by 40 ms (measured: every request of a
    // keep-alive connection took 44 ms, bench/web_latency.py).
    http->set_tcp_nodelay(true);
    // httplib closes a keep-alive connection after 5 requests; a page with its scripts and its
    // polling makes more than that each few seconds.
    http->set_keep_alive_max_count(1000);
    // Each open connection holds one of httplib's threads until it closes, idle or not (its
    // default pool: 8 threads on this 2-core machine, so 8 idle keep-alive or trickling clients
    // stalled every other one). A larger pool, idle connections closed after 2 s (a page polls
    // every 1 to 3 s and reconnects at once) and a 5 s read timeout bound what a few hostile or
    // forgotten clients can hold (README "Web interface": limits).
    http->new_task_queue = [] { return new httplib::ThreadPool(kWebThreads); };
    http->set_keep_alive_timeout(kKeepAliveTimeout.count());
    http->set_read_timeout(kReadTimeout);
    http->set_write_timeout(kReadTimeout);
    // Every reply written (routed, refused by httplib, or an error page) ends a request.
    http->set_logger([this](const httplib::Request& req, const httplib::Response&) {
      if (watch) watch->RequestDone(req.remote_addr, req.remote_port);
    });
    // Only an upload may have a large body; every other request is read whole into memory.
    http->set_payload_max_length(options.max_upload_bytes + (size_t{1} << 20));
    const bool loopback_only = options.tokens == nullptr;
    http->set_pre_routing_handler(
        [this, loopback_only](const httplib::Request& req, httplib::Response& res) {
          if (watch) watch->RequestStarted(req.remote_addr, req.remote_port);
          // Without --tokens anyone who reaches the port is admin, and only this machine can: but
          // a page of any site can reach it through a name that resolves to 127.0.0.1 (DNS
          // rebinding). Its requests carry that name as Host: only loopback names are answered.
          if (loopback_only && !IsLoopbackHost(req.get_header_value("Host"))) {
            Write(req, res,
                  ErrorReply(421,
                             "without --tokens this server answers only requests to "
                             "localhost, 127.0.0.1 or [::1] (Host was '" +
                                 report::Escaped(req.get_header_value("Host")) + "')"));
            return httplib::Server::HandlerResponse::Handled;
          }
          constexpr uint64_t kMaxSmallBody = uint64_t{1} << 16;
          if (req.path != "/api/upload" &&
              (ContentLength(req) > kMaxSmallBody || req.has_header("Transfer-Encoding"))) {
            Write(req, res,
                  ErrorReply(413, "a request body of more than 64 KiB is for /api/upload only"));
            return httplib::Server::HandlerResponse::Handled;
          }
          if (BodylessOrMalformed(req, res)) return httplib::Server::HandlerResponse::Handled;
          return httplib::Server::HandlerResponse::Unhandled;
        });
    PageRoutes();
    ApiRoutes();
    // No route (404), or httplib refused the request: JSON for scripts, a page for browsers.
    http->set_error_handler([this](const httplib::Request& req, httplib::Response& res) {
      if (!res.body.empty()) return;  // an error of a handler, written already
      const std::string message =
          res.status == 404 ? "there is no page " + req.path : "HTTP " + std::to_string(res.status);
      if (JsonErrors(req.path)) {
        res.set_content(json{{"error", message}}.dump(), "application/json");
      } else {
        const bool signed_in = !auth.enabled() || auth.Identify(Credentials(req)).status == 200;
        res.set_content(ErrorPage(res.status, message, signed_in), "text/html; charset=utf-8");
      }
    });
  }

  WebOptions options;
  std::unique_ptr<httplib::Server> http;
  SessionTable sessions;
  WebAuth auth;
  JobsApi jobs;
  std::unique_ptr<UploadForwarder> uploads;
  std::unique_ptr<StudyForwarder> studies;
  LoginThrottle throttle;
  LoginLogBudget log_budget;
  std::unique_ptr<ConnectionWatch> watch;  // set before the listener thread starts
};

WebServer::WebServer(const WebOptions& options, JobStore& store, JobEvents& events,
                     WorkerPool& pool)
    : impl_(std::make_unique<Impl>(options, store, events, pool)) {
  impl_->Routes();
  const std::string& listen = options.listen;
  const auto colon = listen.rfind(':');
  if (colon == std::string::npos) throw ConfigError("web_listen: expected HOST:PORT");
  std::string host = listen.substr(0, colon);
  if (host.size() > 2 && host.front() == '[') host = host.substr(1, host.size() - 2);
  const int port = std::atoi(listen.c_str() + colon + 1);
  auto& http = *impl_->http;
  if (port == 0) {
    port_ = http.bind_to_any_port(host.c_str());
  } else {
    port_ = http.bind_to_port(host.c_str(), port) ? port : -1;
  }
  if (port_ <= 0) throw Error("cannot listen on " + listen + " (web interface)");
  impl_->watch = std::make_unique<ConnectionWatch>(port_, kHeaderDeadline);
  thread_ = std::thread([this] { impl_->http->listen_after_bind(); });
}

WebServer::~WebServer() {
  impl_->http->stop();
  if (thread_.joinable()) thread_.join();
}

}  // namespace mocapnoise::server::web
