#pragma once
// Following a submitted job to its end and fetching its result.

#include <string>

#include "client.h"
#include "output_args.h"

namespace mocapnoise::cli {

// Follows a job until it is final, waiting out a server restart. On a terminal (show), redraws
// one progress line on stderr. Throws RemoteError after timeout_s (0: no limit).
pb::Job WaitFinal(Client& c, const std::string& name, double timeout_s, bool show);

pb::AnalysisResult FetchResult(Client& c, const std::string& name);

// kExitAlert, saying why on stderr, when the job's check is alert; else kExitOk.
int AlertExitCode(const pb::Job& job);

// The exit status of --wait for a job that ended without success: kExitUsage when it FAILED
// with INVALID_ARGUMENT (its input or spec: an unknown marker, a collinear body), as analyze
// exits for the same input; else kExitJobFailed (an analysis failure, a cancelled job).
int FailedJobExitCode(const pb::Job& job);

// What submit and stream print: the job, or with wait (implied by --csv and --plot) its result
// as analyze prints it (WriteAnalysis: table, --json, --csv, -o, --plot). FailedJobExitCode
// when the job did not succeed: the job is printed (JSON on stdout, else its line on stderr) and
// -o and --plot are left as they were. kExitAlert when the result is otherwise fine but the
// job's check against its room's baseline is alert.
int FinishWithJob(Client& c, const pb::Job& job, bool wait, const OutputArgs& out,
                  double wait_timeout_s);

}  // namespace mocapnoise::cli
