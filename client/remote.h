#pragma once
// The CLI's remote commands: talk to a mocapnoised over the v1 API.
// Exit status (README "Exit status", for hooks): 0 done, 2 invalid input or usage,
// 3 the job failed or was cancelled, 4 server unreachable / unauthenticated / not allowed,
// 5 server busy (RESOURCE_EXHAUSTED: retry later), 1 other failure.

#include <CLI/CLI.hpp>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "mocapnoise/report/spec_args.h"

namespace mocapnoise::cli {

constexpr int kExitJobFailed = 3, kExitUnreachable = 4, kExitBusy = 5;

struct RemoteOptions {
  std::string server;      // HOST:PORT; env MOCAPNOISE_SERVER; default 127.0.0.1:50051
  std::string token_file;  // env MOCAPNOISE_TOKEN_FILE; or the token itself in MOCAPNOISE_TOKEN
  std::string tls_ca, tls_cert, tls_key;  // env MOCAPNOISE_TLS_CA / _CERT / _KEY
  double rpc_timeout_s = 30;
};

// Adds --server, --token-file, --tls-ca, --tls-cert, --tls-key to a subcommand.
void AddRemoteOptions(CLI::App* cmd, RemoteOptions& o);

struct SubmitArgs {
  std::string path;
  std::string format = "auto";
  std::optional<double> rate_hz;
  std::string room;
  std::vector<std::string> labels;  // K=V
  std::string request_id;           // default: derived from the file and the request
  bool wait = false, json = false;
  double wait_timeout_s = 0;  // 0: no limit
  report::SpecArgs spec;
};

struct StreamArgs {
  std::string path;  // a recording, or "-" for CSV frames on stdin
  std::string format = "auto";
  std::optional<double> rate_hz;
  std::vector<std::string> markers;  // for stdin: names, in column order (x,y,z each)
  std::string room, name, request_id;
  std::vector<std::string> labels;
  bool realtime = false, wait = false, json = false;
  int batch_frames = 1000;
  report::SpecArgs spec;
};

// Post-capture hook: submits each new, completely written file in a directory once.
struct WatchDirArgs {
  std::string dir;
  std::string pattern = "*.c3d";  // shell glob on the file name
  // A file counts as completely written when its size and mtime have not changed for this long.
  double settle_s = 2;
  double interval_s = 1;  // between directory scans
  // Submitted files, one JSON line each (default DIR/.mocapnoise-submitted.jsonl); with the
  // content-derived request ids it makes restarts resubmit nothing.
  std::string state_file;
  bool once = false;  // one scan (waiting for files that are still settling), then exit
  bool json = false;
  SubmitArgs submit;  // room, labels, format, rate and analysis options for every file
};

int RunSubmit(const RemoteOptions& o, const SubmitArgs& a);
int RunWatchDir(const RemoteOptions& o, const WatchDirArgs& a);
int RunStream(const RemoteOptions& o, const StreamArgs& a);
int RunStatus(const RemoteOptions& o, const std::string& job, bool json);
int RunWatch(const RemoteOptions& o, const std::string& job, bool json);
int RunResult(const RemoteOptions& o, const std::string& job, bool json, bool csv,
              const std::string& plot);
int RunList(const RemoteOptions& o, const std::string& room, const std::string& state,
            const std::string& label, int limit, bool json);
int RunCancel(const RemoteOptions& o, const std::string& job, bool json);
int RunServerStatus(const RemoteOptions& o, bool json);
int RunHealth(const RemoteOptions& o, const std::string& service);

}  // namespace mocapnoise::cli
