// `mocapnoise watch-dir`, the post-capture hook: submits each new, completely written file in a
// directory once, also across restarts.

#include <fnmatch.h>
#include <signal.h>  // NOLINT(modernize-deprecated-headers): POSIX sigaction

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <thread>
#include <tuple>
#include <vector>

#include "check_output.h"
#include "exit_codes.h"
#include "job_output.h"
#include "job_wait.h"
#include "mocapnoise/api/job_state.h"
#include "mocapnoise/error.h"
#include "mocapnoise/io.h"
#include "mocapnoise/static_check.h"
#include "remote_commands.h"
#include "request_args.h"
#include "upload.h"

namespace mocapnoise::cli {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct WatchDirArgs {
  std::string dir;
  std::string pattern = "*.c3d";  // shell glob on the file name
  // A file counts as completely written when its size and mtime have not changed for this long.
  double settle_s = 2;
  double interval_s = 1;  // between directory scans
  // Submitted files, one JSON line each (default DIR/.mocapnoise-submitted.jsonl); with the
  // content-derived request ids it makes restarts resubmit nothing.
  std::string state_file;
  // One scan (waiting for files that are still settling), then exit; a server that cannot
  // take a file now ends the pass with its status (4 unreachable, 5 busy): for cron.
  bool once = false;
  // Follow each submitted job to its end and show it with its check; an alert makes the
  // command exit kExitAlert, a job that did not succeed kExitJobFailed (kExitUsage for its
  // input), when it ends: with --once after the pass, else at SIGINT/SIGTERM (WatchExitCode).
  bool wait = false;
  bool json = false;
  SubmitArgs submit;  // room, labels, format, rate and analysis options for every file
};

std::atomic<bool> g_stop{false};
void OnStopSignal(int) { g_stop = true; }

// KEY=VALUE lines of FILE.labels next to a recording ('#' starts a comment).
std::map<std::string, std::string> SidecarLabels(const fs::path& file) {
  std::map<std::string, std::string> out;
  std::ifstream in(file.string() + ".labels");
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
    if (line.empty()) continue;
    auto eq = line.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw SpecError(file.string() + ".labels:" + std::to_string(n) +
                      ": expected KEY=VALUE, found '" + line + "'");
    }
    out[line.substr(0, eq)] = line.substr(eq + 1);
  }
  return out;
}

// A file replaced by another recording (other size or mtime) is a new file.
std::string FileKey(const std::string& name, uint64_t size, int64_t mtime_ns) {
  return name + "\n" + std::to_string(size) + "\n" + std::to_string(mtime_ns);
}

std::set<std::string> LoadSubmitted(const fs::path& state_path) {
  std::set<std::string> done;
  std::ifstream in(state_path);
  std::string line;
  while (std::getline(in, line)) {
    try {
      json j = json::parse(line);
      done.insert(FileKey(j.at("file"), j.at("size"), j.at("mtime_ns")));
    } catch (const std::exception&) {
      // A line cut by a crash: its file is submitted again, which the request id makes safe.
    }
  }
  return done;
}

// The static check of a file, read here before it is sent: a recording whose markers moved is
// reported instead of filed as noise. nullopt when it is static, when motion is allowed, or
// when this client cannot read it (the server then reports why).
std::optional<StaticCheck> MovedLocally(const fs::path& path, const SubmitArgs& s) {
  if (s.spec.allow_motion) return std::nullopt;
  try {
    ReadOptions o = s.in.Options();
    report::ApplyReadArgs(s.spec, o);
    StaticCheckOptions options;
    options.limit_mm = s.spec.static_limit_mm;
    options.limit_mrad = s.spec.static_limit_mrad;
    StaticCheck c = CheckStatic(ReadRecording(path.string(), o), options);
    if (c.verdict == StaticVerdict::kNotStatic) return c;
  } catch (const std::exception&) {
  }
  return std::nullopt;
}

class DirWatcher {
 public:
  DirWatcher(Client& c, const WatchDirArgs& a, const fs::path& state_path)
      : c_(c), a_(a), done_(LoadSubmitted(state_path)), state_(state_path, std::ios::app) {
    if (!state_) throw SpecError("cannot write the state file " + state_path.string());
  }

  // One pass over the directory; returns whether files are still settling. The files that
  // settled in this pass are submitted in recording order (mtime, then name), so the room's
  // EWMA chart and its latest job follow the sessions, not the directory's order.
  bool Scan() {
    const auto now = std::chrono::steady_clock::now();
    std::set<std::string> present;
    struct Settled {
      int64_t mtime_ns;
      std::string name;
      fs::path path;
      uint64_t size;
    };
    std::vector<Settled> settled;
    for (const auto& e : fs::directory_iterator(a_.dir)) {
      std::string name = e.path().filename().string();
      if (!e.is_regular_file() || name.starts_with(".") || name.ends_with(".labels") ||
          fnmatch(a_.pattern.c_str(), name.c_str(), 0) != 0) {
        continue;
      }
      std::error_code ec;
      uint64_t size = e.file_size(ec);
      auto mtime = fs::last_write_time(e.path(), ec).time_since_epoch();
      if (ec) continue;
      int64_t mtime_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(mtime).count();
      if (done_.count(FileKey(name, size, mtime_ns))) continue;
      present.insert(name);
      auto it = settling_.find(name);
      if (it == settling_.end() || it->second.size != size || it->second.mtime_ns != mtime_ns) {
        settling_[name] = {size, mtime_ns, now};
        continue;
      }
      if (now - it->second.since < std::chrono::duration<double>(a_.settle_s)) continue;
      settled.push_back({mtime_ns, name, e.path(), size});
    }
    std::sort(settled.begin(), settled.end(), [](const Settled& x, const Settled& y) {
      return std::tie(x.mtime_ns, x.name) < std::tie(y.mtime_ns, y.name);
    });
    for (const Settled& f : settled) {
      // A file the server could not take now stops the pass: the later ones wait for it, so
      // the next scan keeps the order.
      if (!Submit(f.path, f.name, f.size, f.mtime_ns)) break;
      done_.insert(FileKey(f.name, f.size, f.mtime_ns));
      settling_.erase(f.name);
    }
    for (auto it = settling_.begin(); it != settling_.end();) {
      it = present.count(it->first) ? std::next(it) : settling_.erase(it);
    }
    return !settling_.empty();
  }

  // The exit status of the jobs seen (README "Exit status"): kExitAlert when some check was
  // alert (the hook must stop the session), else kExitJobFailed when some job failed or was
  // cancelled for other than its input, else kExitUsage when some job FAILED for its input,
  // else kExitOk. With --once, a file the server could not take ends the pass first.
  int WatchExitCode() const {
    if (unavailable_ != kExitOk) return unavailable_;
    if (alerted_) return kExitAlert;
    if (failed_ != kExitOk) return failed_;
    return kExitOk;
  }
  // --once: the status of the server's refusal that stopped the pass (kExitOk: none).
  int unavailable() const { return unavailable_; }

 private:
  struct Seen {
    uint64_t size;
    int64_t mtime_ns;
    std::chrono::steady_clock::time_point since;
  };

  // Submits a settled file and records the outcome in the state file; false when the server
  // could not take it now (unreachable, busy), so the next scan tries again.
  bool Submit(const fs::path& path, const std::string& name, uint64_t size, int64_t mtime_ns) {
    SubmitArgs s = a_.submit;
    s.in.path = path.string();
    json line = {{"file", name}, {"size", size}, {"mtime_ns", mtime_ns}};
    if (auto moved = MovedLocally(path, s)) {
      line["not_static"] = {{"max_displacement_mm", moved->max_displacement_mm},
                            {"worst_marker", moved->worst_marker},
                            {"limit_mm", moved->limit_mm}};
      if (!moved->bodies.empty()) {  // a rigid body's turn (6DOF files)
        line["not_static"]["max_rotation_mrad"] = moved->max_rotation_mrad;
        line["not_static"]["worst_body"] = moved->worst_body;
        line["not_static"]["limit_mrad"] = moved->limit_mrad;
      }
      if (a_.json) {
        std::cout << json({{"file", name},
                           {"static_check", "not_static"},
                           {"reason", moved->reason}})
                         .dump(-1, ' ', true)
                  << "\n"
                  << std::flush;
      } else {
        std::cout << "not static, not submitted: " << name << ": " << moved->reason
                  << " (--allow-motion submits it)\n"
                  << std::flush;
      }
      state_ << line.dump() << "\n" << std::flush;
      return true;
    }
    try {
      pb::Job job = Upload(c_, s, SidecarLabels(path));
      line["job"] = job.name();
      if (a_.wait) {
        job = WaitFinal(c_, job.name(), 0, false);
        line["state"] = api::JobStateName(job.state());
        if (HasCheck(job.check())) line["check"] = job.check().verdict();
        if (job.state() != pb::JOB_STATE_SUCCEEDED) {
          const int rc = FailedJobExitCode(job);
          if (rc == kExitJobFailed || failed_ == kExitOk) failed_ = rc;  // 3 before 2
        } else if (AlertExitCode(job) == kExitAlert) {
          alerted_ = true;
        }
      }
      if (a_.json) {
        std::cout << JobJson(job).dump(-1, ' ', true) << "\n" << std::flush;
      } else {
        std::cout << "submitted " << name << " -> ";
        PrintJobLine(job, std::cout);
        std::cout << std::flush;
      }
    } catch (const RemoteError& err) {
      if (err.exit_code() != kExitUsage) {
        if (a_.once) {  // one pass: the caller (cron) runs it again
          std::cerr << "mocapnoise: " << name << ": " << err.what()
                    << " (--once: not submitted; the next run tries again)\n";
          unavailable_ = err.exit_code();
        } else {
          std::cerr << "mocapnoise: " << name << ": " << err.what() << " (will retry)\n";
        }
        return false;
      }
      line["error"] = err.what();
      std::cerr << "mocapnoise: " << name << " rejected: " << err.what() << "\n";
    } catch (const SpecError& err) {
      line["error"] = err.what();
      std::cerr << "mocapnoise: " << name << " rejected: " << err.what() << "\n";
    }
    state_ << line.dump() << "\n" << std::flush;
    return true;
  }

  Client& c_;
  const WatchDirArgs& a_;
  bool alerted_ = false;
  int failed_ = kExitOk;        // FailedJobExitCode of the jobs that did not succeed
  int unavailable_ = kExitOk;   // --once: why the pass stopped
  std::set<std::string> done_;  // FileKey of every file submitted (or rejected) once
  std::ofstream state_;
  std::map<std::string, Seen> settling_;  // by file name
};

int RunWatchDir(const RemoteOptions& o, const WatchDirArgs& a) {
  if (!fs::is_directory(a.dir)) throw SpecError(a.dir + " is not a directory");
  RemoteOptions lasting = o;
  // A server that is down now is tried again at the next scan (--once: the pass ends there).
  lasting.connect_timeout_s = 0;
  Client c(lasting);
  const fs::path state_path = a.state_file.empty() ? fs::path(a.dir) / ".mocapnoise-submitted.jsonl"
                                                   : fs::path(a.state_file);
  DirWatcher watcher(c, a, state_path);
  signal(SIGINT, OnStopSignal);
  signal(SIGTERM, OnStopSignal);
  std::cerr << "mocapnoise: watching " << a.dir << " for " << a.pattern << "\n";
  while (!g_stop) {
    const bool settling = watcher.Scan();
    if (a.once && (!settling || watcher.unavailable() != kExitOk)) break;
    std::this_thread::sleep_for(std::chrono::duration<double>(a.interval_s));
  }
  return watcher.WatchExitCode();
}

}  // namespace

void AddWatchDirCommand(CLI::App& app, CommandTable& commands) {
  auto remote = std::make_shared<RemoteOptions>();
  auto a = std::make_shared<WatchDirArgs>();
  CLI::App* watch_dir = app.add_subcommand(
      "watch-dir",
      "Post-capture hook: submit each new, completely written file in DIR once (also across "
      "restarts), in recording order: oldest mtime first, equal mtimes by name");
  watch_dir->add_option("DIR", a->dir, "Directory the capture software exports to")->required();
  watch_dir->add_option("--pattern", a->pattern, "Glob on file names")->capture_default_str();
  watch_dir
      ->add_option("--settle", a->settle_s,
                   "Seconds a file's size and mtime must stay unchanged before it is sent")
      ->capture_default_str();
  watch_dir->add_option("--interval", a->interval_s, "Seconds between scans")
      ->capture_default_str();
  watch_dir->add_option("--state-file", a->state_file,
                        "Where submitted files are remembered (default "
                        "DIR/.mocapnoise-submitted.jsonl)");
  watch_dir->add_flag("--once", a->once,
                      "One pass over DIR, then exit (for cron); a server that is unreachable or "
                      "busy ends the pass with exit 4 or 5, the file is tried at the next run");
  watch_dir->add_flag("--json", a->json, "One JSON job per line");
  watch_dir->add_flag("--wait", a->wait,
                      "Wait for each job to finish and show it with its check against the "
                      "room's baseline; at the end exit 9 when some check was alert, else 3 "
                      "when some job failed or was cancelled, else 2 when some job FAILED for "
                      "its input (as submit --wait)");
  watch_dir->add_option("--room", a->submit.room, "Room (default: the token's)");
  watch_dir->add_option("--label", a->submit.labels,
                        "KEY=VALUE for every file; repeatable (FILE.labels adds per-file ones)");
  AddAnalysisOptions(watch_dir, a->submit.in, a->submit.spec);
  AddRemoteOptions(watch_dir, *remote);
  commands.Add(watch_dir, [remote, a] { return RunWatchDir(*remote, *a); });
}

}  // namespace mocapnoise::cli
