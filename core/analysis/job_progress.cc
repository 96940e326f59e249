#include "analysis/job_progress.h"

#include <algorithm>
#include <cmath>

namespace mocapnoise::analysis {

void JobProgress::Report(size_t channel, double fraction, std::string_view stage) {
  std::lock_guard<std::mutex> lock(mu_);
  double& f = fraction_[channel];
  if (!(fraction > f)) return;
  total_ += std::min(fraction, 1.0) - f;
  f = std::min(fraction, 1.0);
  if (f == 1.0) ++done_;
  const double job = done_ == fraction_.size()
                         ? 1.0
                         : std::min(total_ / double(fraction_.size()), std::nextafter(1.0, 0.0));
  if (job > reported_) {
    reported_ = job;
    sink_.Progress(job, stage);
  }
}

void ChannelProgress::Progress(double fraction, std::string_view stage) {
  job_.Report(channel_, std::min(fraction, kFitShare), stage);
}

}  // namespace mocapnoise::analysis
