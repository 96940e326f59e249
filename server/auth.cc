#include "auth.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "digest.h"

namespace mocapnoise::server {

namespace {
constexpr char kRoomProperty[] = "mocapnoise.room";
constexpr char kRolesProperty[] = "mocapnoise.roles";
constexpr char kNameProperty[] = "mocapnoise.token_name";

class TokenProcessor final : public grpc::AuthMetadataProcessor {
 public:
  explicit TokenProcessor(std::shared_ptr<const TokenTable> tokens) : tokens_(std::move(tokens)) {}
  bool IsBlocking() const override { return false; }  // an in-memory lookup

  grpc::Status Process(const InputMetadata& md, grpc::AuthContext* ctx, OutputMetadata*,
                       OutputMetadata*) override {
    auto path = md.find(":path");
    if (path != md.end()) {
      std::string_view p(path->second.data(), path->second.size());
      if (p.starts_with("/grpc.health.v1.Health/") || p.starts_with("/grpc.reflection.")) {
        return grpc::Status::OK;
      }
    }
    auto auth = md.find("authorization");
    if (auth == md.end()) {
      return {grpc::StatusCode::UNAUTHENTICATED,
              "no bearer token: send 'authorization: Bearer <token>' (mocapnoise --token-file "
              "or MOCAPNOISE_TOKEN)"};
    }
    std::string_view value(auth->second.data(), auth->second.size());
    constexpr std::string_view kBearer = "Bearer ";
    if (!value.starts_with(kBearer)) {
      return {grpc::StatusCode::UNAUTHENTICATED, "authorization must be 'Bearer <token>'"};
    }
    const Identity* id = tokens_->Find(std::string(value.substr(kBearer.size())));
    if (!id) return {grpc::StatusCode::UNAUTHENTICATED, "unknown token"};
    std::string roles =
        std::string(id->read ? "r" : "") + (id->submit ? "s" : "") + (id->admin ? "a" : "");
    ctx->AddProperty(kRoomProperty, id->room);
    ctx->AddProperty(kRolesProperty, roles);
    ctx->AddProperty(kNameProperty, id->name);
    ctx->SetPeerIdentityPropertyName(kRoomProperty);
    return grpc::Status::OK;
  }

 private:
  std::shared_ptr<const TokenTable> tokens_;
};

std::string Property(const grpc::AuthContext& ctx, const char* name) {
  auto values = ctx.FindPropertyValues(name);
  return values.empty() ? std::string() : std::string(values[0].data(), values[0].size());
}
}  // namespace

TokenTable TokenTable::Load(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("cannot read token file " + path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw std::invalid_argument(path + ": not valid JSON: " + e.what());
  }
  if (!j.is_object() || !j.contains("tokens") || !j["tokens"].is_array()) {
    throw std::invalid_argument(path + ": expected {\"tokens\": [ ... ]}");
  }
  TokenTable t;
  int index = 0;
  for (const auto& e : j["tokens"]) {
    std::string where = path + ": tokens[" + std::to_string(index++) + "]: ";
    if (!e.is_object()) throw std::invalid_argument(where + "expected an object");
    for (const auto& [key, value] : e.items()) {
      if (key != "name" && key != "room" && key != "roles" && key != "sha256") {
        throw std::invalid_argument(where + "unknown key '" + key +
                                    "' (name, room, roles, sha256)");
      }
    }
    Identity id;
    id.authenticated = true;
    id.name = e.value("name", "");
    if (!e.contains("room") || !e["room"].is_string() || e["room"].get<std::string>().empty()) {
      throw std::invalid_argument(where + "\"room\" must be a non-empty string");
    }
    id.room = e["room"];
    if (!e.contains("roles") || !e["roles"].is_array() || e["roles"].empty()) {
      throw std::invalid_argument(where + "\"roles\" must list read, submit and/or admin");
    }
    for (const auto& r : e["roles"]) {
      std::string role = r.is_string() ? r.get<std::string>() : r.dump();
      if (role == "read") {
        id.read = true;
      } else if (role == "submit") {
        id.submit = true;
      } else if (role == "admin") {
        id.admin = id.submit = id.read = true;
      } else {
        throw std::invalid_argument(where + "unknown role '" + role + "' (read, submit, admin)");
      }
    }
    std::string hash = e.value("sha256", "");
    bool hex = hash.size() == 64 && hash.find_first_not_of("0123456789abcdef") == std::string::npos;
    if (!hex) {
      throw std::invalid_argument(where +
                                  "\"sha256\" must be 64 lower-case hex digits (printf %s TOKEN | "
                                  "sha256sum)");
    }
    if (!t.by_hash_.emplace(hash, id).second) {
      throw std::invalid_argument(where + "the same token hash appears twice");
    }
  }
  return t;
}

const Identity* TokenTable::Find(const std::string& token) const {
  auto it = by_hash_.find(Sha256Hex(token));
  return it == by_hash_.end() ? nullptr : &it->second;
}

std::shared_ptr<grpc::AuthMetadataProcessor> MakeTokenProcessor(
    std::shared_ptr<const TokenTable> tokens) {
  return std::make_shared<TokenProcessor>(std::move(tokens));
}

Identity CallerIdentity(const grpc::ServerContextBase& ctx, bool auth_enabled) {
  Identity id;
  if (!auth_enabled) {
    id.read = id.submit = id.admin = true;
    return id;
  }
  auto auth = ctx.auth_context();
  if (!auth) return id;
  std::string roles = Property(*auth, kRolesProperty);
  id.room = Property(*auth, kRoomProperty);
  id.name = Property(*auth, kNameProperty);
  id.read = roles.find('r') != std::string::npos;
  id.submit = roles.find('s') != std::string::npos;
  id.admin = roles.find('a') != std::string::npos;
  id.authenticated = !id.room.empty();
  return id;
}

}  // namespace mocapnoise::server
