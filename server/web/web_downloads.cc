// JobsApi::Download (web_jobs_api.h): the job's CSV and SVG, written from its stored result by
// the CLI's own writers, so that the web's files are the bytes `result --csv` and
// `result --plot` give for the same job.

#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "convert.h"
#include "mocapnoise/report/analysis_csv.h"
#include "plot/plot.h"
#include "web/web_jobs_api.h"

namespace mocapnoise::server::web {

Reply JobsApi::Download(const Identity& caller, int64_t id, DownloadKind kind) {
  Reply result = Result(caller, id);  // the rights, the state and the cache of GET .../result
  if (result.status != 200) return result;
  nlohmann::json analysis = nlohmann::json::parse(result.body, nullptr, false);
  if (!analysis.is_object() || !analysis.contains("channels")) {
    return ErrorReply(500, "the stored result of " + JobName(id) + " is not an analysis");
  }
  // Result gave the check against the room's baseline under "room_check" (as `result` does):
  // the CSV has its block, the plot draws its band.
  const std::string base = "job-" + std::to_string(id);
  Reply r;
  if (kind == DownloadKind::kCsv) {
    std::ostringstream csv;
    report::WriteAnalysisCsv(analysis, csv);
    r.body = csv.str();
    r.content_type = "text/csv; charset=utf-8";
    r.attachment = base + ".csv";
  } else {
    r.body = cli::JobPlot(analysis, base + ".svg");
    r.content_type = "image/svg+xml";
    r.attachment = base + ".svg";
  }
  return r;
}

}  // namespace mocapnoise::server::web
