#pragma once
// The sequencing shared by the client-streaming calls (UploadRecording, StreamSamples): each
// message is handled on the service's disk threads, one at a time and in order, while gRPC
// reads the next one (read-ahead of one message); gRPC's callback threads never wait for a
// write, an fsync or the store, so status queries stay fast. A message the subclass says is
// only memory work (HandlesInline: a stream's batch of frames) is handled on the gRPC thread
// that read it, still in order: two thread hand-offs less a message (a stream of 3.9 M frames
// in 4096-frame batches went from ~5 to ~1 context switch a batch). The subclass says what a
// message, the end of the stream and an idle timeout mean; this class keeps gRPC's rules (one read
// outstanding, Finish once, delete after both OnDone and the last disk task).

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <utility>

#include "call_support.h"
#include "error_status.h"
#include "executor.h"
#include "jobs.h"

namespace mocapnoise::server {

template <typename Request>
class SequencedReader : public grpc::ServerReadReactor<Request> {
 public:
  // On the timer thread: ends a call that has sent nothing for the idle timeout.
  void OnIdleCheck() {
    std::lock_guard lock(mu_);
    if (finished_) return;
    if (busy_ || std::chrono::steady_clock::now() - last_message_ < idle_timeout_) {
      ScheduleIdleCheck(timer_, idle_, last_message_, idle_timeout_);
      return;
    }
    Done(HandleIdle());
  }

  // On the timer thread (Waker): ends the call if HandleOutsideEnd says so; a call whose disk
  // task runs looks again once that task is done.
  void OnWake() {
    std::lock_guard lock(mu_);
    if (finished_) return;
    if (busy_) {
      wake_pending_ = true;
      return;
    }
    if (Status st = HandleOutsideEnd(); !st.ok()) Done(st);
  }

  void OnReadDone(bool ok) override {
    bool handle_here = false;
    {
      std::lock_guard lock(mu_);
      if (finished_) return;
      // The idle clock is reset when the message has been handled and moved the call on
      // (below); no idle check runs in between, because the message is then being or waiting
      // to be handled.
      if (!ok) ended_ = true;
      if (busy_) {
        read_waiting_ = ok;  // handled when the task for the previous message is done
      } else {
        handle_here = Dispatch();
      }
    }
    while (handle_here) handle_here = HandleInline();
  }

  // The client went away (or the deadline passed): the end of the stream that follows is not a
  // malformed upload, and the status the call ends with says so (metrics, logs).
  void OnCancel() override {
    std::lock_guard lock(mu_);
    cancelled_ = true;
  }

  void OnDone() override {
    if (idle_) idle_->Clear();
    bool last;
    {
      std::lock_guard lock(mu_);
      done_ = true;
      last = !busy_;
    }
    if (last) delete this;  // else the disk task still running deletes it
  }

 protected:
  SequencedReader(grpc::CallbackServerContext* ctx, Executor& disk, Timer& timer,
                  std::chrono::milliseconds idle_timeout)
      : ctx_(ctx), disk_(disk), timer_(timer), idle_timeout_(idle_timeout) {}
  ~SequencedReader() override = default;

  // Call at the end of the subclass's constructor: reads the first message, or finishes at once
  // with `refusal` when it is not OK.
  void Start(const Status& refusal) {
    std::lock_guard lock(mu_);
    if (!refusal.ok()) {
      Done(refusal);
      return;
    }
    idle_ = std::make_shared<ReactorRef<SequencedReader>>(this);
    last_message_ = std::chrono::steady_clock::now();
    ScheduleIdleCheck(timer_, idle_, last_message_, idle_timeout_);
    this->StartRead(&reading_);
  }

  // On a disk thread, one at a time, in order. A status that is not OK finishes the call
  // (after OnFailed); FinishAfterThis() finishes it with OK.
  virtual Status HandleMessage(const Request& message) = 0;
  // On a disk thread, after every message: the client half-closed (or the call broke). The
  // call finishes with the status returned.
  virtual Status HandleEnd() = 0;
  // On the timer thread, with no disk task running: the call has been idle too long. Returns
  // the status to finish with.
  virtual Status HandleIdle() = 0;
  // On the timer thread, with no disk task running, when woken (Waker): a status that is not
  // OK ends the call, its handler having undone what the call left. OK: go on.
  virtual Status HandleOutsideEnd() { return Status::OK; }
  // Something that, called from any thread without the caller's locks held, has the call ask
  // HandleOutsideEnd within a few ms (on the timer thread), so an idle call ends too.
  std::function<void()> Waker() {
    std::lock_guard lock(mu_);
    std::weak_ptr<ReactorRef<SequencedReader>> weak = idle_;
    Timer* timer = &timer_;
    return [weak, timer] { WakeAt(*timer, weak); };
  }
  // On a disk thread: a handler failed with `st`; undo what the call left (spool, job).
  virtual void OnFailed(const Status& st) = 0;
  // Under the lock: whether `message` may be handled on gRPC's thread that read it, because
  // handling it neither writes, fsyncs nor touches the store (a batch of frames copied into
  // memory). That saves two thread hand-offs a message; a failure still goes to a disk thread.
  virtual bool HandlesInline(const Request& /*message*/) const { return false; }
  // Under the lock, just before Finish (logging).
  virtual void OnFinish(const Status&) {}

  // From a handler: the call is complete (e.g. its job already exists); nothing more is read.
  void FinishAfterThis() { finish_now_ = true; }
  // From a handler: the message carried nothing new (an empty batch, a resent chunk), so it
  // does not reset the idle clock. A client cannot hold a call open by sending empty messages,
  // and a client can still send one to learn whether its call is alive.
  void NoProgress() { no_progress_ = true; }

 private:
  static void WakeAt(Timer& timer, const std::weak_ptr<ReactorRef<SequencedReader>>& weak) {
    timer.RunAt(std::chrono::steady_clock::now() + std::chrono::milliseconds(1), [weak] {
      if (auto l = weak.lock()) l->With([](SequencedReader& r) { r.OnWake(); });
    });
  }

  // Under mu_, not busy: hands the message just read (or the end of the stream) to a disk
  // thread and reads the next message meanwhile. Returns true when the caller is to handle
  // the message itself, outside the lock (HandleInline), instead.
  bool Dispatch() {
    busy_ = true;
    const bool end = ended_;
    if (!end) std::swap(reading_, handling_);
    const bool here = !end && HandlesInline(handling_);
    if (!here) disk_.Post([this, end] { HandleOffThread(end); });
    if (!end) this->StartRead(&reading_);
    return here;
  }

  void HandleOffThread(bool end) {
    Status st = Run(end);
    if (!st.ok()) OnFailed(st);
    // A message read meanwhile that is handled inline is handled here too: this is a disk
    // thread, and the call stays in order.
    while (Complete(st, end)) {
      end = false;
      st = Run(false);
      if (!st.ok()) OnFailed(st);
    }
  }

  // On the gRPC thread that read handling_ (Dispatch returned true): handles it. Returns true
  // when the next message is to be handled the same way.
  bool HandleInline() {
    const Status st = Run(false);
    if (!st.ok()) {
      // Undoing (spool, job) is disk and store work: a disk thread finishes the call.
      disk_.Post([this, st] {
        OnFailed(st);
        Complete(st, false);  // finishes the call (the status is not OK)
      });
      return false;
    }
    return Complete(st, false);
  }

  Status Run(bool end) {
    try {
      return end ? HandleEnd() : HandleMessage(handling_);
    } catch (const std::exception& e) {
      return StatusFor(e);  // the one mapping: store, input, spec, limits, out of memory, bugs
    }
  }

  // After a message (or the end) was handled with `st`: finishes the call, or moves it on to
  // the message read meanwhile. Returns true when that message is for the caller to handle
  // (Dispatch); may delete this (then returns false).
  bool Complete(const Status& st, bool end) {
    bool last = false, here = false;
    {
      std::lock_guard lock(mu_);
      busy_ = false;
      if (!no_progress_) last_message_ = std::chrono::steady_clock::now();
      no_progress_ = false;
      if (wake_pending_ && !finished_) {  // woken while busy: look again now the task is done
        wake_pending_ = false;
        WakeAt(timer_, idle_);
      }
      if (!finished_ && !done_) {
        if (!st.ok() || end || finish_now_) {
          Done(st);
        } else if (read_waiting_ || ended_) {
          read_waiting_ = false;
          here = Dispatch();
        }
      }
      last = done_ && !busy_;
    }
    if (last) delete this;
    return here;
  }

  void Done(const Status& st) {
    finished_ = true;
    // OnCancel and the failed read that ends the stream come in either order.
    const bool gone = cancelled_ || ctx_->IsCancelled();
    const Status shown = gone && !st.ok() ? Status(StatusCode::CANCELLED, st.error_message()) : st;
    OnFinish(shown);
    this->Finish(shown);
  }

  grpc::CallbackServerContext* const ctx_;
  Executor& disk_;
  Timer& timer_;
  const std::chrono::milliseconds idle_timeout_;
  // mu_ guards the flags below it, shared by gRPC's threads, the disk task and the timer.
  std::mutex mu_;
  bool busy_ = false;          // a disk task for this call is queued or running
  bool cancelled_ = false;     // OnCancel: the client is gone
  bool done_ = false;          // OnDone ran: the last of OnDone and the disk task deletes
  bool read_waiting_ = false;  // reading_ holds a message read while the disk task was busy
  bool ended_ = false;         // the client half-closed (or the call broke)
  bool finished_ = false;      // Finish was called
  bool wake_pending_ = false;  // OnWake came while a disk task ran
  std::shared_ptr<ReactorRef<SequencedReader>> idle_;
  std::chrono::steady_clock::time_point last_message_;  // of the last message that moved on
  bool no_progress_ = false;                            // set by the handler running now
  Request reading_;                                     // the read in flight
  Request handling_;         // the message the disk task handles (only it touches it while busy_)
  bool finish_now_ = false;  // set by the disk task
};

}  // namespace mocapnoise::server
