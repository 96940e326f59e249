#include "block_spooler.h"

#include <algorithm>
#include <utility>

#include "frames_file.h"

namespace mocapnoise::server {

int AppendFrameSegments(SpoolFile& file, const FrameBlocks::View& v, uint64_t from, uint64_t upto) {
  while (from < upto) {
    const uint64_t n = std::min(upto - from, v.frames_per_block - from % v.frames_per_block);
    const int err = EmitSegment(v.FrameValues(from), v.BlockOf(from).f32, n, v.values_per_frame,
                                [&file](const char* p, size_t k) { return file.Append(p, k); });
    if (err != 0) return err;
    from += n;
  }
  return 0;
}

BlockSpooler::BlockSpooler(SpoolFile& file, const FrameBlocks& frames, uint64_t written,
                           std::function<void(uint64_t)> on_written)
    : file_(file),
      frames_(frames),
      on_written_(std::move(on_written)),
      written_(written),
      wanted_(written) {
  thread_ = std::thread([this] { Loop(); });
}

BlockSpooler::~BlockSpooler() { Stop(); }

uint64_t BlockSpooler::Written() {
  std::lock_guard lock(mu_);
  return written_;
}

int BlockSpooler::Stored(uint64_t frames) {
  const uint64_t whole = frames / frames_.frames_per_block() * frames_.frames_per_block();
  std::lock_guard lock(mu_);
  if (whole > wanted_) {
    wanted_ = whole;
    cv_.notify_all();
  }
  return error_;
}

int BlockSpooler::Finish(uint64_t* written) {
  {
    std::lock_guard lock(mu_);
    finishing_ = true;
    cv_.notify_all();
  }
  if (thread_.joinable()) thread_.join();
  std::lock_guard lock(mu_);
  *written = written_;
  return error_;
}

void BlockSpooler::Stop() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
    cv_.notify_all();
  }
  if (thread_.joinable()) thread_.join();
}

void BlockSpooler::Loop() {
  std::unique_lock lock(mu_);
  for (;;) {
    cv_.wait(lock, [&] { return stop_ || finishing_ || (wanted_ > written_ && error_ == 0); });
    if (stop_ || error_ != 0 || (finishing_ && written_ == wanted_)) return;
    const uint64_t from = written_, upto = wanted_;
    lock.unlock();
    // Blocks are written whole and in order, a frames-file segment each; the frames up to
    // `upto` do not change.
    const FrameBlocks::View v = frames_.Snapshot();
    uint64_t done = from;
    int err = 0;
    while (done < upto && err == 0) {
      err = AppendFrameSegments(file_, v, done, done + v.frames_per_block);
      if (err == 0) done += v.frames_per_block;
      lock.lock();
      const bool stop = stop_;
      written_ = done;
      error_ = err;
      lock.unlock();
      if (stop) break;
      if (err == 0 && on_written_) on_written_(done);
    }
    lock.lock();
  }
}

}  // namespace mocapnoise::server
