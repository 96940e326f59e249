#pragma once
// Writes an open stream's full frame blocks to its spool file, one frames-file segment each
// (frames_file.h: float32 when the block holds float32 values), on a thread of its own, so the
// stream's next messages are handled while the disk writes (an O_DIRECT write of an 8 MiB
// block waits for the device). Blocks never move once stored (frame_blocks.h), so the thread
// reads them while the stream appends.

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>

#include "frame_blocks.h"
#include "spool_file.h"

namespace mocapnoise::server {

// Appends frames [from, upto) of `v` to `file` as frames-file segments, one per block they
// fall in, each in its block's width. Returns 0 or the errno of the write that failed.
int AppendFrameSegments(SpoolFile& file, const FrameBlocks::View& v, uint64_t from, uint64_t upto);

class BlockSpooler {
 public:
  // Appends to `file` the frames of `frames` from frame `written` (a whole number of blocks)
  // on, a whole block at a time;
  // both outlive this, and nothing else writes `file` until Finish or Stop has returned.
  // `on_written(frames in the file)` runs on the spooler's thread after each block it wrote
  // (so a slow store write there delays the disk, never the stream's messages).
  BlockSpooler(SpoolFile& file, const FrameBlocks& frames, uint64_t written,
               std::function<void(uint64_t)> on_written = {});
  ~BlockSpooler();  // Stop()
  BlockSpooler(const BlockSpooler&) = delete;
  BlockSpooler& operator=(const BlockSpooler&) = delete;

  // The stream holds `frames` frames now: the whole blocks among them are to be written.
  // Returns the errno of a write that failed (the first; nothing is written after it), else 0.
  int Stored(uint64_t frames);
  // Frames in the file now (the rest of those Stored are in memory only).
  uint64_t Written();
  // Waits until the whole blocks of the frames Stored so far are written and ends the thread;
  // *written receives the frames in the file. Returns the errno of a failed write, else 0.
  int Finish(uint64_t* written);
  // Ends the thread after the write in progress, writing nothing more (the stream is dropped).
  void Stop();

 private:
  void Loop();

  SpoolFile& file_;
  const FrameBlocks& frames_;
  const std::function<void(uint64_t)> on_written_;
  std::mutex mu_;
  std::condition_variable cv_;
  uint64_t written_;        // under mu_: frames in the file
  uint64_t wanted_ = 0;     // under mu_: frames of whole blocks Stored so far
  int error_ = 0;           // under mu_: errno of the first failed write
  bool finishing_ = false;  // under mu_: write what is wanted, then end
  bool stop_ = false;       // under mu_: end now
  std::thread thread_;
};

}  // namespace mocapnoise::server
