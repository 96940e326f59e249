#pragma once
// mocapnoised configuration with one documented precedence, applied explicitly:
//   defaults < config file (--config, JSON) < environment (MOCAPNOISED_<KEY>) < flags.
// (CLI11 2.1 alone would put the config file above the environment.)

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace mocapnoise::server {

struct ServerConfig {
  std::string listen = "127.0.0.1:50051";
  std::string data_dir;
  int workers = 0;  // 0: one per core (ResolveThreads: at most 64)
  std::string tokens;
  std::string tls_cert, tls_key, tls_client_ca;
  uint64_t max_upload_mb = 2048;
  uint64_t max_stream_frames = uint64_t{1} << 27;
  int64_t max_queued = 1000;
  // Resource bounds (see ServiceOptions for what each protects against).
  int max_uploads = 64;
  int max_uploads_per_room = 16;
  double idle_timeout_s = 60;
  uint64_t min_free_disk_mb = 256;
  uint64_t max_stream_mb = 1024;
  uint64_t max_streams_mb = 4096;
  uint64_t stream_cache_mb = 256;
  double stream_cache_idle_s = 60;
  double max_rate_hz = 100000;
  int max_channels = 3000;
  uint64_t max_result_mb = 64;
  uint64_t max_job_memory_mb = 4096;
  int max_attempts = 3;
  // "sqlite" (jobs.db in data_dir) or a PostgreSQL URI postgres://… for several replicas.
  std::string store = "sqlite";
  double lease_s = 30;
  // Close client connections after this long (0: never) so a balancer can spread them anew.
  double max_connection_age_s = 0;
  // A connection that has not finished its handshake (silent TCP) is closed after this long;
  // one without calls after max_connection_idle_s (gRPC's GOAWAY; clients reconnect).
  double handshake_timeout_s = 10;
  double max_connection_idle_s = 600;
  double upload_ttl_h = 24;
  double drain_s = 5;
  bool reflection = true;
  std::string admin_listen;         // empty: no admin HTTP port
  std::string admin_token_file;     // empty: /metrics without a bearer token (loopback only)
  bool admin_without_auth = false;  // the explicit opt-in to an open /metrics off loopback
  std::string health_listen;        // empty: no plaintext health-only port
  std::string web_listen;           // empty: no web interface (server/web/)

  // Where each value came from ("default", "file", "env", "flag"), by key.
  std::map<std::string, std::string> source;
};

// One entry per key: its flag is --KEY with '_' written '-', its variable MOCAPNOISED_KEY.
struct ConfigKey {
  std::string key;
  std::string help;
};
const std::vector<ConfigKey>& ConfigKeys();

// Resolves the layers. `flags` holds the values given on the command line (by key). Throws
// ConfigError naming the key, its source and what was expected (unknown keys in the
// file, bad numbers, missing data_dir).
ServerConfig ResolveConfig(const std::map<std::string, std::string>& flags,
                           const std::string& config_file,
                           const std::map<std::string, std::string>& env);

// "key = value  (source)" a line, secrets redacted, then the fixed limits that are no keys
// ("stream_max_markers = 1000  (fixed)").
std::string FormatConfig(const ServerConfig& c);

std::string RedactDsn(const std::string& dsn);  // hides a password in a URI

}  // namespace mocapnoise::server
