// Analyze's progress and thread budget. Progress: one fraction for the whole analysis that
// never goes back and ends at 1, whatever the number of channels and threads (issue 17 defect 3:
// a channel's fit fraction was passed straight through, so a job showed 1.0 after its first
// channel's fit). Threads: spec.threads bounds the whole analysis, estimators included (defect
// 4), and the results are the same bits for every thread count.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "analysis/job_progress.h"
#include "mocapnoise/analysis.h"
#include "mocapnoise/simulate.h"

namespace mocapnoise {
namespace {

class RecordingSink final : public ProgressSink {
 public:
  void Progress(double fraction, std::string_view) override {
    std::lock_guard lock(mu);
    fractions.push_back(fraction);
  }
  std::mutex mu;
  std::vector<double> fractions;
};

TEST(AnalysisProgress, NeverDecreasesAndEndsAtOne) {
  NoiseModel model;
  model.h_0 = 1e-5;
  SimulationOptions so;
  so.duration_s = 60;  // 7200 samples per axis: enough octaves to fit
  for (int markers : {1, 2}) {
    for (int threads : {1, 2, 3}) {
      so.markers = markers;
      Recording rec = SimulateRecording(model, so);
      AnalysisSpec spec;
      spec.threads = threads;
      FitOptions fit;
      fit.bootstrap = 0;
      fit.max_gm = 1;
      fit.max_sin = 0;
      spec.fit = fit;
      RecordingSink sink;
      AnalysisResult r = Analyze(rec, spec, sink);
      const std::string where =
          std::to_string(markers) + " marker(s), " + std::to_string(threads) + " thread(s)";
      ASSERT_EQ(r.channels.size(), DefaultChannels(rec).size()) << where;
      ASSERT_FALSE(sink.fractions.empty()) << where;
      // More reports than channels: the fits' own progress is part of it.
      EXPECT_GT(sink.fractions.size(), r.channels.size()) << where;
      for (size_t i = 1; i < sink.fractions.size(); ++i) {
        EXPECT_GT(sink.fractions[i], sink.fractions[i - 1]) << where << ", report " << i;
      }
      EXPECT_EQ(sink.fractions.back(), 1.0) << where;  // exactly, not within ulps
      for (double f : sink.fractions) {
        EXPECT_GT(f, 0.0);
        EXPECT_LE(f, 1.0);
      }
      // Not done before the last channel is: 1.0 appears exactly once, at the end.
      EXPECT_EQ(std::count(sink.fractions.begin(), sink.fractions.end(), 1.0), 1) << where;
    }
  }
}

// The job's fraction from its channels' own: with S structures tried a channel reports
// min((s+1)/S, 0.99) for s < S, then 1. Summing those increments rounds: one channel after
// another, 7 channels of 15 structures ended at 0.9999999999999983 and 3 of 13 at
// 1.0000000000000002 before "done" came from counting the channels.
TEST(AnalysisProgress, JobFractionIsExactlyOneOnlyWhenEveryChannelIsDone) {
  for (int structures = 1; structures <= 30; ++structures) {
    for (size_t channels : {1u, 2u, 3u, 4u, 6u, 7u, 12u, 13u, 78u}) {
      for (bool interleaved : {false, true}) {
        RecordingSink sink;
        analysis::JobProgress job(sink, channels);
        std::vector<double> steps;
        for (int s = 0; s < structures; ++s) steps.push_back(std::min((s + 1.0) / structures, 1.0));
        auto report = [&](size_t c, size_t k) {
          if (k < steps.size()) {
            analysis::ChannelProgress(job, c).Progress(steps[k], "fit");
          } else {
            job.Report(c, 1.0, "done");
          }
        };
        if (interleaved) {
          for (size_t k = 0; k <= steps.size(); ++k) {
            for (size_t c = 0; c < channels; ++c) report(c, k);
          }
        } else {
          for (size_t c = 0; c < channels; ++c) {
            for (size_t k = 0; k <= steps.size(); ++k) report(c, k);
          }
        }
        const std::string where = std::to_string(channels) + " channels, " +
                                  std::to_string(structures) + " structures" +
                                  (interleaved ? ", interleaved" : "");
        ASSERT_FALSE(sink.fractions.empty()) << where;
        EXPECT_EQ(sink.fractions.back(), 1.0) << where;
        EXPECT_EQ(std::count(sink.fractions.begin(), sink.fractions.end(), 1.0), 1) << where;
        for (size_t i = 1; i < sink.fractions.size(); ++i) {
          ASSERT_GT(sink.fractions[i], sink.fractions[i - 1]) << where;
        }
        ASSERT_LE(*std::max_element(sink.fractions.begin(), sink.fractions.end()), 1.0) << where;
      }
    }
  }
}

int ThreadsOfThisProcess() {
  std::ifstream in("/proc/self/status");
  std::string key;
  while (in >> key) {
    if (key == "Threads:") {
      int n = 0;
      in >> n;
      return n;
    }
  }
  return -1;
}

Recording LongRecording(int markers, double duration_s) {
  NoiseModel model;
  model.h_0 = 1e-5;
  model.h_m2 = 1e-9;
  SimulationOptions so;
  so.markers = markers;
  so.rate_hz = 1000;
  so.duration_s = duration_s;
  return SimulateRecording(model, so);
}

TEST(AnalysisThreads, OneThreadMeansOneThreadEstimatorsIncluded) {
  // 2.1 M samples: each estimator pass lasts long enough for the sampler to see its threads.
  const Recording rec = LongRecording(1, 2100);
  AnalysisSpec spec;
  spec.channels = {"M1.x"};
  spec.estimators = {Estimator::kOadev, Estimator::kMdev, Estimator::kHdev};
  spec.threads = 1;
  std::atomic<bool> done{false};
  std::atomic<int> most{0};
  std::atomic<int> samples{0};
  std::thread sampler([&] {
    while (!done) {
      most = std::max(most.load(), ThreadsOfThisProcess());
      ++samples;
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });
  // Counted once the sampler runs: it is one more thread, and a sanitizer's runtime may start
  // a background thread of its own with the first thread the process creates.
  while (samples < 2) std::this_thread::yield();
  const int before = ThreadsOfThisProcess();
  EXPECT_GT(before, 0);
  ProgressSink sink;
  Analyze(rec, spec, sink);
  done = true;
  sampler.join();
  EXPECT_LE(most.load(), before) << "threads = 1 started estimator threads";
}

TEST(AnalysisThreads, ResultsAreTheSameBitsForEveryThreadCount) {
  const Recording rec = LongRecording(2, 300);  // 300 k samples: split into parts
  AnalysisSpec spec;
  spec.estimators = {Estimator::kOadev, Estimator::kMdev, Estimator::kTotdev};
  spec.channels = {"M1.x", "M2.y", "dist(M1,M2)"};
  ProgressSink sink;
  std::vector<AnalysisResult> runs;
  for (int threads : {1, 2, 3, 8}) {
    spec.threads = threads;
    runs.push_back(Analyze(rec, spec, sink));
  }
  for (size_t r = 1; r < runs.size(); ++r) {
    ASSERT_EQ(runs[r].channels.size(), runs[0].channels.size());
    for (size_t c = 0; c < runs[0].channels.size(); ++c) {
      const auto& a = runs[0].channels[c].curves;
      const auto& b = runs[r].channels[c].curves;
      ASSERT_EQ(a.size(), b.size());
      for (size_t e = 0; e < a.size(); ++e) {
        ASSERT_EQ(a[e].second.size(), b[e].second.size());
        for (size_t i = 0; i < a[e].second.size(); ++i) {
          EXPECT_EQ(a[e].second[i].dev, b[e].second[i].dev)
              << "run " << r << " channel " << c << " estimator " << e << " point " << i;
        }
      }
    }
  }
}

}  // namespace
}  // namespace mocapnoise
