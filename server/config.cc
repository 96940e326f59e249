#include "config.h"

#include <arpa/inet.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <type_traits>
#include <variant>

#include "mocapnoise/error.h"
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
      {"max_rate_hz", "Highest sampling rate a recording or stream may declare, Hz"},
      {"max_channels", "Most channels (marker axes, distances, columns) one recording may have"},
      {"max_result_mb", "Largest result a job may store, MiB (larger: the job fails)"},
      {"max_job_memory_mb",
       "Memory one analysis may need (estimated before it starts); larger jobs fail"},
      {"store",
       "sqlite (default: DATA_DIR/jobs.db) or postgres://USER@HOST:PORT/DB shared by replicas"},
      {"max_connection_age_s",
       "Close each client connection after this many seconds (0 = never), to rebalance"},
      {"lease_s", "Seconds a running job stays claimed without a heartbeat (replicas)"},
      {"max_attempts", "Start-ups a job may be interrupted by before it is failed (poison guard)"},
      {"upload_ttl_h", "Hours an unfinished upload is kept for resuming"},
      {"drain_s", "Seconds in-flight RPCs get on shutdown before they are cancelled"},
      {"reflection", "Serve gRPC server reflection (true/false)"},
      {"health_listen",
       "HOST:PORT of a plaintext port serving only grpc.health.v1 (probes); off when empty"},
      {"admin_listen",
       "HOST:PORT of the admin HTTP port (/metrics, /healthz, /readyz); off when empty"},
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
      {"max_rate_hz", &C::max_rate_hz},
      {"max_channels", &C::max_channels},
      {"max_result_mb", &C::max_result_mb},
      {"max_job_memory_mb", &C::max_job_memory_mb},
      {"store", &C::store},
      {"max_connection_age_s", &C::max_connection_age_s},
      {"lease_s", &C::lease_s},
      {"max_attempts", &C::max_attempts},
      {"upload_ttl_h", &C::upload_ttl_h},
      {"drain_s", &C::drain_s},
      {"reflection", &C::reflection},
      {"health_listen", &C::health_listen},
      {"admin_listen", &C::admin_listen},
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
  for (const auto& k : ConfigKeys()) {
    std::string name = "MOCAPNOISED_";
    for (char c : k.key) name.push_back(static_cast<char>(std::toupper(c)));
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
  check(c.workers >= 0 && c.workers <= 256, "workers", "expected 0..256");
  check(c.max_upload_mb >= 1, "max_upload_mb", "expected at least 1");
  check(c.max_queued >= 1, "max_queued", "expected at least 1");
  check(c.max_uploads >= 1 && c.max_uploads <= 100000, "max_uploads", "expected 1..100000");
  check(c.max_uploads_per_room >= 1, "max_uploads_per_room", "expected at least 1");
  check(c.idle_timeout_s >= 0.1 && c.idle_timeout_s <= 86400, "idle_timeout_s",
        "expected 0.1..86400 s");
  check(c.max_stream_mb >= 1, "max_stream_mb", "expected at least 1");
  check(c.max_rate_hz > 0 && std::isfinite(c.max_rate_hz), "max_rate_hz",
        "expected a positive number of Hz");
  check(c.max_channels >= 1, "max_channels", "expected at least 1");
  check(c.max_result_mb >= 1, "max_result_mb", "expected at least 1");
  check(c.max_job_memory_mb >= 16, "max_job_memory_mb", "expected at least 16");
  check(c.admin_listen.empty() || IsLoopback(c.admin_listen) ||
            (!c.tls_cert.empty() && !c.tokens.empty()),
        "admin_listen",
        "the admin port serves /metrics without authentication: bind it to a loopback address "
        "(127.0.0.1:PORT) unless the server has --tls-cert and --tokens");
  check(c.max_attempts >= 1 && c.max_attempts <= 100, "max_attempts", "expected 1..100");
  check(c.upload_ttl_h > 0 && c.upload_ttl_h <= 24 * 365, "upload_ttl_h", "expected (0, 8760] h");
  check(c.store == "sqlite" || c.store.rfind("postgres://", 0) == 0 ||
            c.store.rfind("postgresql://", 0) == 0,
        "store", "expected sqlite or a postgres:// URI");
  check(c.max_connection_age_s >= 0, "max_connection_age_s", "expected >= 0 s");
  check(c.lease_s >= 1 && c.lease_s <= 3600, "lease_s", "expected 1..3600 s");
  check(c.drain_s >= 0 && c.drain_s <= 600 && std::isfinite(c.drain_s), "drain_s",
        "expected 0..600 s");
  check(c.tls_cert.empty() == c.tls_key.empty(), "tls_cert", "tls_cert and tls_key go together");
  check(c.tls_client_ca.empty() || !c.tls_cert.empty(), "tls_client_ca",
        "mTLS needs tls_cert and tls_key too");
  check(c.listen.rfind(':') != std::string::npos, "listen", "expected HOST:PORT");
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
  return out.str();
}

bool IsLoopback(const std::string& listen) {
  // Literal addresses only: a name such as "127.example.org" may resolve anywhere.
  auto colon = listen.rfind(':');
  if (colon == std::string::npos) return false;
  std::string host = listen.substr(0, colon);
  if (host == "localhost" || host == "[::1]") return true;
  in_addr a{};
  if (host.find_first_not_of("0123456789.") != std::string::npos ||
      inet_pton(AF_INET, host.c_str(), &a) != 1) {
    return false;
  }
  return (ntohl(a.s_addr) >> 24) == 127;
}

}  // namespace mocapnoise::server
