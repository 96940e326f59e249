#pragma once
// The connection of the remote commands to a mocapnoised: address, token and TLS from flags or
// the environment, and failed calls as RemoteError (exit_codes.h) with the exit status they map
// to.

#include <grpcpp/grpcpp.h>

#include <CLI/CLI.hpp>
#include <memory>
#include <string>

#include "exit_codes.h"  // RemoteError
#include "mocapnoise/api/status_code.h"
#include "mocapnoise/v1/noise_analysis_service.grpc.pb.h"

namespace mocapnoise::cli {

namespace pb = ::mocapnoise::v1;

struct RemoteOptions {
  std::string server;      // HOST:PORT; env MOCAPNOISE_SERVER; default 127.0.0.1:50051
  std::string token_file;  // env MOCAPNOISE_TOKEN_FILE; or the token itself in MOCAPNOISE_TOKEN
  std::string tls_ca, tls_cert, tls_key;  // env MOCAPNOISE_TLS_CA / _CERT / _KEY
  double rpc_timeout_s = 30;
  // How long the first connection may take before the server counts as unreachable; 0: no
  // wait (watch-dir, which retries a server that is down at its next scan).
  double connect_timeout_s = 2.5;  // so a server that is down is reported within 3 s
};

// Adds --server, --token-file, --tls-ca, --tls-cert, --tls-key, --rpc-timeout and
// --connect-timeout to a subcommand.
void AddRemoteOptions(CLI::App* cmd, RemoteOptions& o);

using api::StatusCodeName;

class Client {
 public:
  // Connects within o.connect_timeout_s. Throws SpecError for an unreadable token or TLS file,
  // and for a server off this machine without --tls-ca (a token must not travel in
  // plaintext); RemoteError (exit 4) when no connection was made in time.
  explicit Client(const RemoteOptions& o);

  // A context with the token and, when timeout_s > 0 (unary calls), a deadline.
  std::unique_ptr<grpc::ClientContext> Context(double timeout_s) const;

  [[noreturn]] void Fail(const grpc::Status& st) const;
  void Check(const grpc::Status& st) const {
    if (!st.ok()) Fail(st);
  }

  pb::NoiseAnalysisService::Stub& stub() { return *stub_; }
  const std::shared_ptr<grpc::Channel>& channel() const { return channel_; }
  const RemoteOptions& options() const { return o_; }

 private:
  RemoteOptions o_;
  std::string server_, token_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<pb::NoiseAnalysisService::Stub> stub_;
};

}  // namespace mocapnoise::cli
