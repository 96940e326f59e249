#pragma once
// Uploading a recording file (UploadRecording, resumed after a broken connection), for the
// `submit` command (registered in remote_commands.h) and watch-dir.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "client.h"
#include "local_input.h"
#include "mocapnoise/report/spec_args.h"
#include "output_args.h"

namespace mocapnoise::cli {

struct SubmitArgs {
  CommonInput in;  // FILE and how it is read (--format, --rate, --tau0)
  std::string room;
  std::vector<std::string> labels;  // K=V
  std::string request_id;           // default: derived from the file and the request
  bool wait = false;
  double wait_timeout_s = 0;  // 0: no limit
  report::SpecArgs spec;
  OutputArgs out;  // --json, --csv, -o, --plot
};

// Uploads one file and returns the job it created. extra_labels add to a.labels (those win).
// Throws SpecError for a bad request, RemoteError when the server refuses it.
pb::Job Upload(Client& c, const SubmitArgs& a,
               const std::map<std::string, std::string>& extra_labels);

}  // namespace mocapnoise::cli
