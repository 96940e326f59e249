#pragma once
// The sequencing shared by the client-streaming calls (UploadRecording, StreamSamples): each
// message is handled on the service's disk threads, one at a time and in order, while gRPC
// reads the next one (read-ahead of one message); gRPC's callback threads never wait for a
// write, an fsync or the store, so status queries stay fast. The subclass says what a message,
// the end of the stream and an idle timeout mean; this class keeps gRPC's rules (one read
// outstanding, Finish once, delete after both OnDone and the last disk task).

#include <grpcpp/grpcpp.h>

#include <chrono>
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

  void OnReadDone(bool ok) override {
    std::lock_guard lock(mu_);
    if (finished_) return;
    last_message_ = std::chrono::steady_clock::now();
    if (!ok) ended_ = true;
    if (busy_) {
      read_waiting_ = ok;  // handled when the disk task for the previous message is done
    } else {
      Dispatch();
    }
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
  // On a disk thread: a handler failed with `st`; undo what the call left (spool, job).
  virtual void OnFailed(const Status& st) = 0;
  // Under the lock, just before Finish (logging).
  virtual void OnFinish(const Status&) {}

  // From a handler: the call is complete (e.g. its job already exists); nothing more is read.
  void FinishAfterThis() { finish_now_ = true; }

 private:
  // Under mu_, not busy: hands the message just read (or the end of the stream) to a disk
  // thread and reads the next message meanwhile.
  void Dispatch() {
    busy_ = true;
    const bool end = ended_;
    if (!end) std::swap(reading_, handling_);
    disk_.Post([this, end] { HandleOffThread(end); });
    if (!end) this->StartRead(&reading_);
  }

  void HandleOffThread(bool end) {
    Status st;
    try {
      st = end ? HandleEnd() : HandleMessage(handling_);
    } catch (const std::exception& e) {
      st = StatusFor(e);  // the one mapping: store, input, spec, limits, out of memory, bugs
    }
    if (!st.ok()) OnFailed(st);
    bool last = false;
    {
      std::lock_guard lock(mu_);
      busy_ = false;
      last_message_ = std::chrono::steady_clock::now();
      if (!finished_ && !done_) {
        if (!st.ok() || end || finish_now_) {
          Done(st);
        } else if (read_waiting_ || ended_) {
          read_waiting_ = false;
          Dispatch();
        }
      }
      last = done_ && !busy_;
    }
    if (last) delete this;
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
  std::shared_ptr<ReactorRef<SequencedReader>> idle_;
  std::chrono::steady_clock::time_point last_message_;
  Request reading_;          // the read in flight
  Request handling_;         // the message the disk task handles (only it touches it while busy_)
  bool finish_now_ = false;  // set by the disk task
};

}  // namespace mocapnoise::server
