#pragma once
// Per-room bearer tokens. The token file stores only SHA-256 hashes:
//   {"tokens": [{"name": "room-a hook", "room": "room-a", "roles": ["submit", "read"],
//                "sha256": "<hex of sha256(token)>"}]}
// Roles: read (get, list, watch, wait, results, status), submit (upload, stream, cancel; own
// room), admin (everything, every room). Clients send "authorization: Bearer <token>".

#include <grpcpp/grpcpp.h>
#include <grpcpp/security/auth_metadata_processor.h>

#include <map>
#include <memory>
#include <string>

namespace mocapnoise::server {

struct Identity {
  std::string room;  // empty with auth off: the request's room (default "default")
  bool read = false, submit = false, admin = false;
  bool authenticated = false;  // false: development mode without tokens
  std::string name;
};

class TokenTable {
 public:
  // Throws std::runtime_error naming the file and the entry that is wrong.
  static TokenTable Load(const std::string& path);
  const Identity* Find(const std::string& token) const;
  size_t size() const { return by_hash_.size(); }

 private:
  std::map<std::string, Identity> by_hash_;
};

// Rejects calls without a known token (UNAUTHENTICATED) before any handler runs; health checks
// and reflection are exempt. Adds the identity as auth-context properties.
std::shared_ptr<grpc::AuthMetadataProcessor> MakeTokenProcessor(
    std::shared_ptr<const TokenTable> tokens);

// The caller's identity; everyone is admin when auth is off.
Identity CallerIdentity(const grpc::ServerContextBase& ctx, bool auth_enabled);

}  // namespace mocapnoise::server
