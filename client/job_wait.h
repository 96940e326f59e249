#pragma once
// Following a submitted job to its end and fetching its result.

#include <string>

#include "client.h"

namespace mocapnoise::cli {

// Follows a job until it is final, waiting out a server restart. On a terminal (show), redraws
// one progress line on stderr. Throws RemoteError after timeout_s (0: no limit).
pb::Job WaitFinal(Client& c, const std::string& name, double timeout_s, bool show);

pb::AnalysisResult FetchResult(Client& c, const std::string& name);

// What submit and stream print: the job, or with wait its result (the analyze table, or the
// analyze --json document); kExitJobFailed when the job did not succeed.
int FinishWithJob(Client& c, const pb::Job& job, bool wait, bool json_out, double wait_timeout_s);

}  // namespace mocapnoise::cli
