#include "thread_priority.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

namespace mocapnoise::server {

void SetThisThreadRole(ThreadRole role) {
  const auto tid = static_cast<id_t>(::syscall(SYS_gettid));
  ::setpriority(PRIO_PROCESS, tid, static_cast<int>(role));
}

}  // namespace mocapnoise::server
