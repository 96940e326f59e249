#include "config.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <type_traits>
#include <variant>

#include "accept_guard.h"
#include "listener_watch.h"
#include "mocapnoise/api/loopback.h"
#include "mocapnoise/error.h"
#include "rate_bounds.h"
#include "upload_admission.h"

namespace mocapnoise::server {

const std::vector<ConfigKey>& ConfigKeys() {
  static const std::vector<ConfigKey> keys = {
      {"listen", "Address to serve gRPC on (HOST:PORT)"},
      {"data_dir", "Directory for the job database and spool files (created if missing)"},
      {"workers", "Analyses run at once (0 = one per core, at most 64)"},
      {"tokens", "Token file (JSON with SHA-256 hashes and roles); required off loopback"},
      {"tls_cert", "PEM certificate chain of the server"},
      {"tls_key", "PEM private key of the server"},
      {"tls_client_ca", "PEM CA bundle: require and verify client certificates (mTLS)"},
      {"max_upload_mb", "Largest upload accepted, MiB"},
      {"max_stream_frames", "Most frames one StreamSamples call may carry"},
      {"max_queued", "Queued jobs beyond which new submissions get RESOURCE_EXHAUSTED"},
      {"max_uploads", "UploadRecording and StreamSamples calls open at once, all rooms"},
      {"max_uploads_per_room", "UploadRecording and StreamSamples calls open at once, per room"},
      {"idle_timeout_s",
       "Seconds an upload or stream may send nothing before it is ended (DEADLINE_EXCEEDED)"},
      {"min_free_disk_mb",
       "Free space the data directory keeps: below it new uploads get RESOURCE_EXHAUSTED"},
      {"max_stream_mb", "Most position data (8 bytes a value) one stream may carry, MiB"},
      {"max_streams_mb",
       "Position data all open streams may hold in memory together, MiB (beyond it a stream "
       "gets RESOURCE_EXHAUSTED)"},
      {"stream_cache_mb",
       "Memory of ended streams kept for the next one (for stream_cache_idle_s at most), MiB: "
       "faster ingest, held while idle (0 = none)"},
      {"stream_cache_idle_s",
       "How long the kept memory of an ended stream waits for the next stream before it is "
       "given back, s"},
      {"max_rate_hz", "Highest sampling rate a recording or stream may declare, Hz"},
      {"max_channels", "Most channels (marker axes, distances, columns) one recording may have"},
      {"max_result_mb", "Largest result a job may store, MiB (larger: the job fails)"},
      {"max_job_memory_mb",
       "Memory one analysis may need (estimated before it starts); larger jobs fail"},
      {"store",
       "sqlite (default: DATA_DIR/jobs.db) or postgres://USER@HOST:PORT/DB shared by replicas"},
      {"max_connection_age_s",
       "Close each client connection after this many seconds (0 = never), to rebalance"},
      {"handshake_timeout_s",
       "Seconds a new connection has to complete its handshake (TLS, HTTP/2 preface and "
       "SETTINGS) before it is closed"},
      {"max_connection_idle_s",
       "Close a client connection after this many seconds without a call (0 = never)"},
      {"lease_s", "Seconds a running job stays claimed without a heartbeat (replicas)"},
      {"max_attempts", "Start-ups a job may be interrupted by before it is failed (poison guard)"},
      {"upload_ttl_h", "Hours an unfinished upload is kept for resuming"},
      {"drain_s", "Seconds in-flight RPCs get on shutdown before they are cancelled"},
      {"reflection", "Serve gRPC server reflection (true/false)"},
      {"health_listen",
       "HOST:PORT of a plaintext port serving only grpc.health.v1 (probes); off when empty"},
      {"admin_listen",
       "HOST:PORT of the admin HTTP port (/metrics, /healthz, /readyz); off when empty. "
       "Off loopback it needs admin_token_file or admin_without_auth"},
      {"admin_token_file",
       "File holding the bearer token /metrics then requires (Authorization: Bearer TOKEN; "
       "Prometheus: authorization credentials_file); none when empty"},
      {"admin_without_auth",
       "Serve /metrics without a token off loopback too (true/false): only on a network "
       "where anyone who reaches the port may read it"},
      {"web_listen",
       "HOST:PORT of the web interface (HTTPS with --tls-cert, the same tokens); off when empty"},
  };
  return keys;
}

namespace {

template <typename T>
T ParseNumber(const std::string& key, const std::string& value, const std::string& source) {
  std::istringstream in(value);
  T v{};
  in >> v;
  if (!in || !in.eof()) {
    throw ConfigError(key + " (" + source + "): expected a number, got '" + value + "'");
  }
  return v;
}

// Where each key's value lives in ServerConfig (every ConfigKeys() entry has one).
using Field =
    std::variant<std::string ServerConfig::*, int ServerConfig::*, int64_t ServerConfig::*,
                 uint64_t ServerConfig::*, double ServerConfig::*, bool ServerConfig::*>;

const std::map<std::string, Field>& Fields() {
  using C = ServerConfig;
  static const std::map<std::string, Field> fields = {
      {"listen", &C::listen},
      {"data_dir", &C::data_dir},
      {"workers", &C::workers},
      {"tokens", &C::tokens},
      {"tls_cert", &C::tls_cert},
      {"tls_key", &C::tls_key},
      {"tls_client_ca", &C::tls_client_ca},
      {"max_upload_mb", &C::max_upload_mb},
      {"max_stream_frames", &C::max_stream_frames},
      {"max_queued", &C::max_queued},
      {"max_uploads", &C::max_uploads},
      {"max_uploads_per_room", &C::max_uploads_per_room},
      {"idle_timeout_s", &C::idle_timeout_s},
      {"min_free_disk_mb", &C::min_free_disk_mb},
      {"max_stream_mb", &C::max_stream_mb},
      {"max_streams_mb", &C::max_streams_mb},
      {"stream_cache_mb", &C::stream_cache_mb},
      {"stream_cache_idle_s", &C::stream_cache_idle_s},
      {"max_rate_hz", &C::max_rate_hz},
      {"max_channels", &C::max_channels},
      {"max_result_mb", &C::max_result_mb},
      {"max_job_memory_mb", &C::max_job_memory_mb},
      {"store", &C::store},
      {"max_connection_age_s", &C::max_connection_age_s},
      {"handshake_timeout_s", &C::handshake_timeout_s},
      {"max_connection_idle_s", &C::max_connection_idle_s},
      {"lease_s", &C::lease_s},
      {"max_attempts", &C::max_attempts},
      {"upload_ttl_h", &C::upload_ttl_h},
      {"drain_s", &C::drain_s},
      {"reflection", &C::reflection},
      {"health_listen", &C::health_listen},
      {"admin_listen", &C::admin_listen},
      {"admin_token_file", &C::admin_token_file},
      {"admin_without_auth", &C::admin_without_auth},
      {"web_listen", &C::web_listen},
  };
  return fields;
}

void Assign(ServerConfig& c, const Field& field, const std::string& key, const std::string& value,
            const std::string& source) {
  std::visit(
      [&](auto member) {
        auto& target = c.*member;
        using T = std::decay_t<decltype(target)>;
        if constexpr (std::is_same_v<T, std::string>) {
          target = value;
        } else if constexpr (std::is_same_v<T, bool>) {
          if (value != "true" && value != "false") {
            throw ConfigError(key + " (" + source + "): expected true or false, got '" + value +
                              "'");
          }
          target = value == "true";
        } else {
          target = ParseNumber<T>(key, value, source);
        }
      },
      field);
}

// Levenshtein distance, for "did you mean" on a mistyped variable.
size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::string EnvName(const std::string& key) {
  std::string name = "MOCAPNOISED_";
  for (char c : key) name.push_back(static_cast<char>(std::toupper(static_cast<unsigned char>(c))));
  return name;
}

// A MOCAPNOISED_* variable that is no key is a typo (MOCAPNOISED_MAX_UPLOADZ): refused like an
// unknown key of the config file, with the closest variable. MOCAPNOISED_TEST_* are the test
// hooks (crash_blame.h), not configuration.
void CheckEnvNames(const std::map<std::string, std::string>& env) {
  for (const auto& [name, value] : env) {
    if (name.rfind("MOCAPNOISED_", 0) != 0 || name.rfind("MOCAPNOISED_TEST_", 0) == 0) continue;
    std::string closest;
    size_t best = std::string::npos;
    bool known = false;
    for (const auto& k : ConfigKeys()) {
      const std::string candidate = EnvName(k.key);
      if (candidate == name) known = true;
      if (const size_t d = EditDistance(name, candidate); d < best) {
        best = d;
        closest = candidate;
      }
    }
    if (known) continue;
    std::string msg = "unknown environment variable " + name +
                      " (every MOCAPNOISED_<KEY> is a key of mocapnoised --help";
    if (best <= 3) msg += "; did you mean " + closest + "?";
    throw ConfigError(msg + ")");
  }
}

// HOST:PORT with a port gRPC and the HTTP server take as written: above 65535 gRPC would
// wrap the number round and listen on another port.
bool ValidListenAddress(const std::string& address) {
  const auto port = mocapnoise::api::PortOf(address);
  return port && *port <= 65535;
}

}  // namespace

ServerConfig ResolveConfig(const std::map<std::string, std::string>& flags,
                           const std::string& config_file,
                           const std::map<std::string, std::string>& env) {
  std::map<std::string, std::pair<std::string, std::string>> values;  // key -> (value, source)
  std::set<std::string> known;
  for (const auto& k : ConfigKeys()) known.insert(k.key);

  if (!config_file.empty()) {
    std::ifstream in(config_file);
    if (!in) throw ConfigError("cannot read config file " + config_file);
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(in);
    } catch (const std::exception& e) {
      throw ConfigError(config_file + ": not valid JSON: " + e.what());
    }
    if (!j.is_object()) throw ConfigError(config_file + ": expected a JSON object");
    for (const auto& [key, v] : j.items()) {
      if (!known.count(key)) {
        throw ConfigError(config_file + ": unknown key '" + key +
                          "' (mocapnoised --help lists the keys)");
      }
      std::string text = v.is_string() ? v.get<std::string>() : v.dump();
      values[key] = {text, "file " + config_file};
    }
  }
  CheckEnvNames(env);
  for (const auto& k : ConfigKeys()) {
    const std::string name = EnvName(k.key);
    if (auto it = env.find(name); it != env.end()) values[k.key] = {it->second, "env " + name};
  }
  for (const auto& [key, v] : flags) values[key] = {v, "flag"};

  ServerConfig c;
  for (const auto& k : ConfigKeys()) c.source[k.key] = "default";
  for (const auto& [key, vs] : values) {
    const auto& [v, src] = vs;
    c.source[key] = src;
    Assign(c, Fields().at(key), key, v, src);
  }
  auto check = [&](bool ok, const std::string& key, const std::string& what) {
    if (!ok) throw ConfigError(key + " (" + c.source[key] + "): " + what);
  };
  check(!c.data_dir.empty(), "data_dir", "required: where jobs and uploads are kept");
  check(c.workers >= 0 && c.workers <= 64, "workers",
        "expected 0..64 (0 = one per core); got " + std::to_string(c.workers));
  check(c.max_upload_mb >= 1, "max_upload_mb", "expected at least 1");
  check(c.max_queued >= 1, "max_queued", "expected at least 1");
  check(c.max_uploads >= 1 && c.max_uploads <= 100000, "max_uploads", "expected 1..100000");
  check(c.max_uploads_per_room >= 1, "max_uploads_per_room", "expected at least 1");
  check(c.idle_timeout_s >= 0.1 && c.idle_timeout_s <= 86400, "idle_timeout_s",
        "expected 0.1..86400 s");
  check(c.max_stream_mb >= 1, "max_stream_mb", "expected at least 1");
  check(c.max_streams_mb >= 16, "max_streams_mb", "expected at least 16");
  check(c.stream_cache_idle_s >= 0.1 && c.stream_cache_idle_s <= 3600, "stream_cache_idle_s",
        "expected 0.1..3600 s");
  check(c.max_rate_hz >= kMinRateHz && std::isfinite(c.max_rate_hz), "max_rate_hz",
        "expected a number of Hz of at least min_rate_hz (" + RateText(kMinRateHz) + ")");
  check(c.max_channels >= 1, "max_channels", "expected at least 1");
  check(c.max_result_mb >= 1, "max_result_mb", "expected at least 1");
  check(c.max_job_memory_mb >= 16, "max_job_memory_mb", "expected at least 16");
  // The admin port is plaintext HTTP whatever the gRPC port has (--tls-cert and --tokens do
  // not cover it): off loopback, /metrics needs its own token or an explicit opt-in.
  check(c.admin_listen.empty() || mocapnoise::api::IsLoopbackAddress(c.admin_listen) ||
            !c.admin_token_file.empty() || c.admin_without_auth,
        "admin_listen",
        "the admin port serves /metrics in plaintext HTTP: off a loopback address (" +
            c.admin_listen +
            ") give --admin-token-file FILE (scrapers then send Authorization: Bearer TOKEN) "
            "or, to let anyone who reaches the port read it, --admin-without-auth true");
  check(!c.admin_without_auth || c.admin_token_file.empty(), "admin_without_auth",
        "true contradicts --admin-token-file (" + c.admin_token_file + "): give one of them");
  check(c.max_attempts >= 1 && c.max_attempts <= 100, "max_attempts", "expected 1..100");
  check(c.upload_ttl_h > 0 && c.upload_ttl_h <= 24 * 365, "upload_ttl_h", "expected (0, 8760] h");
  check(c.store == "sqlite" || c.store.rfind("postgres://", 0) == 0 ||
            c.store.rfind("postgresql://", 0) == 0,
        "store", "expected sqlite or a postgres:// URI");
  check(c.max_connection_age_s >= 0, "max_connection_age_s", "expected >= 0 s");
  check(c.handshake_timeout_s >= 0.1 && c.handshake_timeout_s <= 600, "handshake_timeout_s",
        "expected 0.1..600 s");
  check(c.max_connection_idle_s >= 0 && c.max_connection_idle_s <= 86400 * 365,
        "max_connection_idle_s", "expected 0..31536000 s (0 = never)");
  check(c.lease_s >= 1 && c.lease_s <= 3600, "lease_s", "expected 1..3600 s");
  check(c.drain_s >= 0 && c.drain_s <= 600 && std::isfinite(c.drain_s), "drain_s",
        "expected 0..600 s");
  check(c.tls_cert.empty() == c.tls_key.empty(), "tls_cert", "tls_cert and tls_key go together");
  check(c.tls_client_ca.empty() || !c.tls_cert.empty(), "tls_client_ca",
        "mTLS needs tls_cert and tls_key too");
  check(ValidListenAddress(c.listen), "listen",
        "--listen expects HOST:PORT with a port 0..65535, got '" + c.listen + "'");
  check(c.admin_listen.empty() || ValidListenAddress(c.admin_listen), "admin_listen",
        "--admin-listen expects HOST:PORT with a port 0..65535, got '" + c.admin_listen + "'");
  check(c.web_listen.empty() || ValidListenAddress(c.web_listen), "web_listen",
        "--web-listen expects HOST:PORT with a port 0..65535, got '" + c.web_listen + "'");
  // As the gRPC port: off loopback only with TLS and tokens (the page is served with them).
  check(c.web_listen.empty() || mocapnoise::api::IsLoopbackAddress(c.web_listen) ||
            (!c.tls_cert.empty() && !c.tokens.empty()),
        "web_listen",
        "the web interface off loopback needs --tls-cert, --tls-key and --tokens (plaintext "
        "without authentication is for development on 127.0.0.1 only)");
  check(c.health_listen.empty() || ValidListenAddress(c.health_listen), "health_listen",
        "--health-listen expects HOST:PORT with a port 0..65535, got '" + c.health_listen + "'");
  return c;
}

std::string RedactDsn(const std::string& dsn) {
  // postgres://user:secret@host/db -> postgres://user:(hidden)@host/db
  auto scheme = dsn.find("://");
  auto at = dsn.find('@');
  if (scheme == std::string::npos || at == std::string::npos) return dsn;
  auto colon = dsn.find(':', scheme + 3);
  if (colon == std::string::npos || colon > at) return dsn;
  return dsn.substr(0, colon + 1) + "(hidden)" + dsn.substr(at);
}

std::string FormatConfig(const ServerConfig& c) {
  std::ostringstream out;
  for (const auto& k : ConfigKeys()) {
    std::string value = std::visit(
        [&](auto member) {
          const auto& v = c.*member;
          using T = std::decay_t<decltype(v)>;
          if constexpr (std::is_same_v<T, std::string>) {
            return v;
          } else if constexpr (std::is_same_v<T, bool>) {
            return std::string(v ? "true" : "false");
          } else {
            return std::to_string(v);
          }
        },
        Fields().at(k.key));
    if (k.key == "tls_key" && !value.empty()) value = "(set; not shown)";
    if (k.key == "store") value = RedactDsn(value);
    out << k.key << " = " << value << "  (" << c.source.at(k.key) << ")\n";
  }
  // The limits that are not keys, beside those that are (upload_admission.h).
  out << "stream_max_markers = " << kMaxStreamMarkers << "  (fixed)\n";
  out << "stream_max_marker_name_chars = " << kMaxMarkerNameChars << "  (fixed)\n";
  out << "min_rate_hz = " << kMinRateHz << "  (fixed)\n";
  // Connections are bounded by descriptors (accept_guard.h), from the limit in force at start.
  const long fd_limit = DescriptorLimit();
  out << "descriptor_limit = " << fd_limit << "  (RLIMIT_NOFILE hard limit, raised to at start)\n";
  out << "connection_descriptor_reserve = " << DescriptorReserve(fd_limit, c.max_uploads)
      << "  (derived: max_uploads + 64, at most half of descriptor_limit; new connections are "
         "closed at accept while fewer are free)\n";
  return out.str();
}

}  // namespace mocapnoise::server
