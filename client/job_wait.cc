#include "job_wait.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>

#include "check_output.h"
#include "exit_codes.h"
#include "job_output.h"
#include "mocapnoise/api/job_state.h"
#include "mocapnoise/report/escape.h"
#include "recording_options.h"

namespace mocapnoise::cli {

using nlohmann::json;

pb::Job WaitFinal(Client& c, const std::string& name, double timeout_s, bool show) {
  auto start = std::chrono::steady_clock::now();
  int unavailable = 0;
  while (true) {
    pb::WaitJobRequest req;
    req.set_name(name);
    req.mutable_timeout()->set_seconds(show ? 1 : 30);
    pb::Job job;
    auto ctx = c.Context(show ? 31 : 60);
    grpc::Status st = c.stub().WaitJob(ctx.get(), req, &job);
    if (st.error_code() == grpc::UNAVAILABLE && ++unavailable < 30) {
      std::this_thread::sleep_for(std::chrono::seconds(1));  // server restarting: wait for it
      continue;
    }
    c.Check(st);
    unavailable = 0;
    const bool is_final = api::IsFinal(job.state());
    if (show) {
      std::fprintf(stderr, "\r%s %-9s %3.0f%% %-24.24s", name.c_str(),
                   api::JobStateName(job.state()).c_str(), 100 * job.progress_fraction(),
                   job.stage().c_str());
      if (is_final) std::fprintf(stderr, "\n");
    }
    if (is_final) return job;
    double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (timeout_s > 0 && waited > timeout_s) {
      throw RemoteError(kExitFailure, name + " is still " + api::JobStateName(job.state()) +
                                          " after " + std::to_string(static_cast<int>(timeout_s)) +
                                          " s");
    }
  }
}

pb::AnalysisResult FetchResult(Client& c, const std::string& name) {
  pb::GetResultRequest req;
  req.set_name(name);
  pb::AnalysisResult r;
  auto ctx = c.Context(c.options().rpc_timeout_s);
  c.Check(c.stub().GetResult(ctx.get(), req, &r));
  return r;
}

int AlertExitCode(const pb::Job& job) {
  if (job.check().verdict() == "not_checked") {  // not an error: exit 0, but never silent
    std::cerr << "mocapnoise: " << job.name() << ": check: not_checked ("
              << report::Escaped(job.check().reason()) << ")\n";
  }
  if (job.check().verdict() != "alert") return kExitOk;
  std::cerr << "mocapnoise: " << job.name() << ": alert against baseline "
            << report::Escaped(job.check().baseline()) << ": "
            << report::Escaped(job.check().reason()) << "\n";
  return kExitAlert;
}

int FailedJobExitCode(const pb::Job& job) {
  const bool bad_input =
      job.state() == pb::JOB_STATE_FAILED && job.error().code() == "INVALID_ARGUMENT";
  return bad_input ? kExitUsage : kExitJobFailed;
}

int FinishWithJob(Client& c, const pb::Job& job, bool wait, const OutputArgs& out,
                  double wait_timeout_s) {
  if (!wait && !out.NeedsResult()) {
    WriteOutput(out, [&](std::ostream& o) {
      if (out.json) {
        o << JobJson(job).dump(1, ' ', true) << "\n";
      } else {
        PrintJobLine(job, o);
      }
    });
    return kExitOk;
  }
  pb::Job done = WaitFinal(c, job.name(), wait_timeout_s, !out.json && isatty(2));
  if (done.state() != pb::JOB_STATE_SUCCEEDED) {
    if (out.json) {
      std::cout << JobJson(done).dump(1, ' ', true) << "\n";
    } else {
      PrintJobLine(done, std::cerr);
    }
    return FailedJobExitCode(done);
  }
  pb::AnalysisResult r = FetchResult(c, done.name());
  if (!out.json && !out.csv && (out.output.empty() || out.output == "-")) {
    PrintJobLine(done, std::cout);
  }
  json analysis = json::parse(r.analysis_json());
  if (HasCheck(r.check())) analysis["room_check"] = CheckJson(r.check());  // as `result` does
  WriteAnalysis(analysis, out);
  // A recording that moved is no noise measurement: hooks see it (README "Exit status").
  const int rc = ResultExitCode(analysis, /*motion_fails=*/true, out.strict);
  return rc == kExitOk ? AlertExitCode(done) : rc;
}

}  // namespace mocapnoise::cli
