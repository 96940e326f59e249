#include "thread_priority.h"

#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

namespace mocapnoise::server {

void SetThisThreadRole(ThreadRole role) {
  const auto tid = static_cast<pid_t>(::syscall(SYS_gettid));
  if (role == ThreadRole::kAnalysis) {
    sched_param param{};
    ::sched_setscheduler(tid, SCHED_BATCH, &param);
  }
  ::setpriority(PRIO_PROCESS, static_cast<id_t>(tid), static_cast<int>(role));
}

}  // namespace mocapnoise::server
