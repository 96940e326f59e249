#include "require_role.h"

#include <string>

namespace mocapnoise::server {

const char* RoleName(Role role) {
  switch (role) {
    case Role::kRead:
      return "read";
    case Role::kSubmit:
      return "submit";
  }
  return "?";
}

grpc::Status RequireRole(const Identity& caller, Role role) {
  const bool held = role == Role::kRead ? caller.read : caller.submit;
  if (held) return grpc::Status::OK;
  return {grpc::StatusCode::PERMISSION_DENIED,
          std::string("this token lacks the '") + RoleName(role) + "' role"};
}

}  // namespace mocapnoise::server
