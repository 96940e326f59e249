#include "client.h"

#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "exit_codes.h"
#include "mocapnoise/error.h"
#include "mocapnoise/report/escape.h"

namespace mocapnoise::cli {

namespace {

int ExitFor(grpc::StatusCode c) {
  switch (c) {
    case grpc::INVALID_ARGUMENT:
    case grpc::NOT_FOUND:
    case grpc::ALREADY_EXISTS:
    case grpc::FAILED_PRECONDITION:
    case grpc::OUT_OF_RANGE:
      return kExitUsage;
    case grpc::UNAVAILABLE:
    case grpc::DEADLINE_EXCEEDED:
    case grpc::UNAUTHENTICATED:
    case grpc::PERMISSION_DENIED:
      return kExitUnreachable;
    case grpc::RESOURCE_EXHAUSTED:
      return kExitBusy;
    default:
      return kExitFailure;
  }
}

std::string Env(const char* name) {
  const char* v = std::getenv(name);
  return v ? v : "";
}

// The flag's value, else the environment variable's.
std::string FlagOrEnv(const std::string& flag, const char* env) {
  return !flag.empty() ? flag : Env(env);
}

std::string ReadWhole(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SpecError(std::string("cannot read ") + what + " " + path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

bool IsLoopbackTarget(const std::string& target) {
  std::string host = target.substr(0, target.rfind(':'));
  return host == "127.0.0.1" || host == "localhost" || host == "[::1]" ||
         host.rfind("127.", 0) == 0;
}

std::string ReadToken(const RemoteOptions& o) {
  std::string token_file = FlagOrEnv(o.token_file, "MOCAPNOISE_TOKEN_FILE");
  if (token_file.empty()) return Env("MOCAPNOISE_TOKEN");
  std::string token = ReadWhole(token_file, "token file");
  while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back()))) {
    token.pop_back();
  }
  return token;
}

// TLS when a CA is given; otherwise only a server on this machine, over local credentials.
std::shared_ptr<grpc::ChannelCredentials> Credentials(const RemoteOptions& o,
                                                      const std::string& server) {
  std::string ca = FlagOrEnv(o.tls_ca, "MOCAPNOISE_TLS_CA");
  std::string cert = FlagOrEnv(o.tls_cert, "MOCAPNOISE_TLS_CERT");
  std::string key = FlagOrEnv(o.tls_key, "MOCAPNOISE_TLS_KEY");
  if (!ca.empty()) {
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = ReadWhole(ca, "CA bundle");
    if (!cert.empty()) {
      ssl.pem_cert_chain = ReadWhole(cert, "client certificate");
      ssl.pem_private_key = ReadWhole(key, "client key");
    }
    return grpc::SslCredentials(ssl);
  }
  if (IsLoopbackTarget(server)) return grpc::experimental::LocalCredentials(LOCAL_TCP);
  throw SpecError("server " + server +
                  " is not on this machine: give --tls-ca (the server's CA) so "
                  "the connection is encrypted");
}

}  // namespace

void AddRemoteOptions(CLI::App* cmd, RemoteOptions& o) {
  cmd->add_option("--server", o.server,
                  "mocapnoised address HOST:PORT (env MOCAPNOISE_SERVER; default "
                  "127.0.0.1:50051)");
  cmd->add_option("--token-file", o.token_file,
                  "File holding the bearer token (env MOCAPNOISE_TOKEN_FILE, or the token in "
                  "MOCAPNOISE_TOKEN)");
  cmd->add_option("--tls-ca", o.tls_ca,
                  "CA bundle of the server's certificate (env MOCAPNOISE_TLS_CA)");
  cmd->add_option("--tls-cert", o.tls_cert,
                  "Client certificate for mTLS (env MOCAPNOISE_TLS_CERT)");
  cmd->add_option("--tls-key", o.tls_key, "Client key for mTLS (env MOCAPNOISE_TLS_KEY)");
  cmd->add_option("--rpc-timeout", o.rpc_timeout_s, "Deadline of each short call, s")
      ->capture_default_str();
  cmd->add_option("--connect-timeout", o.connect_timeout_s,
                  "Seconds to reach the server before it is reported unreachable (exit 4; env "
                  "MOCAPNOISE_CONNECT_TIMEOUT)")
      ->envname("MOCAPNOISE_CONNECT_TIMEOUT")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
}

Client::Client(const RemoteOptions& o) : o_(o) {
  server_ = FlagOrEnv(o.server, "MOCAPNOISE_SERVER");
  if (server_.empty()) server_ = "127.0.0.1:50051";
  token_ = ReadToken(o);
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(256 << 20);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, 60000);
  // Short reconnect backoff: a server that is still starting is reached within the connect
  // timeout, not after gRPC's default 1 s, 1.6 s, 2.6 s ... steps.
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 500);
  channel_ = grpc::CreateCustomChannel(server_, Credentials(o, server_), args);
  stub_ = pb::NoiseAnalysisService::NewStub(channel_);
  const auto deadline = std::chrono::system_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(o.connect_timeout_s * 1000));
  if (o.connect_timeout_s > 0 && !channel_->WaitForConnected(deadline)) {
    char seconds[32];
    std::snprintf(seconds, sizeof seconds, "%g", o.connect_timeout_s);
    throw RemoteError(kExitUnreachable,
                      "server " + server_ + ": UNAVAILABLE: no connection within " + seconds +
                          " s (--connect-timeout; is mocapnoised running there, and do "
                          "--server, --tls-ca and the client certificate match it?)");
  }
}

std::unique_ptr<grpc::ClientContext> Client::Context(double timeout_s) const {
  auto ctx = std::make_unique<grpc::ClientContext>();
  if (!token_.empty()) ctx->AddMetadata("authorization", "Bearer " + token_);
  if (timeout_s > 0) {
    ctx->set_deadline(std::chrono::system_clock::now() +
                      std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000)));
  }
  return ctx;
}

void Client::Fail(const grpc::Status& st) const {
  std::string msg = "server " + server_ + ": " + StatusCodeName(st.error_code()) + ": " +
                    report::Escaped(st.error_message());
  if (st.error_code() == grpc::UNAVAILABLE) {
    msg += " (is mocapnoised running there? --server or MOCAPNOISE_SERVER)";
  }
  throw RemoteError(ExitFor(st.error_code()), msg);
}

}  // namespace mocapnoise::cli
