#pragma once
// The one check of a caller's role (auth.h: read for get, list, watch, wait, results and
// status; submit for upload, stream and cancel; admin holds both), used by every handler and
// reactor.

#include <grpcpp/support/status.h>

#include "auth.h"

namespace mocapnoise::server {

enum class Role { kRead, kSubmit };

const char* RoleName(Role role);  // "read", "submit": the token file's words

// OK when `caller` holds `role`, else PERMISSION_DENIED "this token lacks the 'ROLE' role".
grpc::Status RequireRole(const Identity& caller, Role role);

}  // namespace mocapnoise::server
