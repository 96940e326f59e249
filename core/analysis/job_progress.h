#pragma once
// The progress of one Analyze call: one fraction for the whole analysis, from the channels'
// own (each channel's fit reports as it goes; channels run in parallel).

#include <cstddef>
#include <mutex>
#include <string_view>
#include <vector>

#include "mocapnoise/analysis.h"

namespace mocapnoise::analysis {

// The job's fraction done: the mean of its channels' fractions, reported to the caller's sink
// only when it grows (channels run in parallel and each reports its own fit's progress). It is
// exactly 1 when every channel is done and below 1 before: the running sum of the increments
// rounds, so it can land a few ulps either side of 1.
class JobProgress {
 public:
  JobProgress(ProgressSink& sink, size_t channels) : sink_(sink), fraction_(channels, 0.0) {}
  // Channel `channel` is `fraction` done (1: its result is complete).
  void Report(size_t channel, double fraction, std::string_view stage);
  bool Cancelled() const { return sink_.Cancelled(); }

 private:
  ProgressSink& sink_;
  std::mutex mu_;
  std::vector<double> fraction_;
  double total_ = 0, reported_ = 0;
  size_t done_ = 0;  // channels at 1
};

// What one channel's analysis (its fit) sees as its sink.
class ChannelProgress final : public ProgressSink {
 public:
  ChannelProgress(JobProgress& job, size_t channel) : job_(job), channel_(channel) {}
  // The fit reaching 1 is not the channel done (its result is still assembled): cap below 1.
  void Progress(double fraction, std::string_view stage) override;
  bool Cancelled() const override { return job_.Cancelled(); }

 private:
  static constexpr double kFitShare = 0.99;
  JobProgress& job_;
  size_t channel_;
};

}  // namespace mocapnoise::analysis
