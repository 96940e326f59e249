#pragma once
// Admission of uploads and streams: how many may be open at once (all rooms and per room),
// one writer per upload id, the queue bound counted with the uploads still in flight, and the
// free-disk reserve. A plain class the reactors ask; it knows nothing of gRPC calls.

#include <grpcpp/support/status.h>

#include <cstddef>
#include <cstdint>
#include <map>
#include <mutex>
#include <set>
#include <string>

namespace mocapnoise::server {

struct AdmissionLimits {
  // Calls open at once. Each holds a descriptor, a reactor and (uploads) a spool file.
  int max_open = 64;
  int max_open_per_room = 16;
  // New uploads are refused while the data directory's file system has less free space than
  // this, so that the store can still write job states and results.
  uint64_t min_free_disk_bytes = uint64_t{256} << 20;
  // Queued jobs plus uploads that passed their header and will queue one.
  int64_t max_queued = 1000;
  std::string data_dir;
};

// Fixed bounds of a StreamSamples header (not configurable; --print-config shows them as
// "fixed"). The marker names become channel names (M.x, dist(A,B)) in results, logs and
// metrics, so their number and length are bounded before the stream's job is created.
constexpr int kMaxStreamMarkers = 1000;
constexpr size_t kMaxMarkerNameChars = 64;

// Queue places one room's uploads in progress may reserve: half of --max-queued, at least 1.
int64_t RoomQueueShare(int64_t max_queued);

class UploadAdmission {
 public:
  explicit UploadAdmission(AdmissionLimits limits) : limits_(std::move(limits)) {}

  // A call was opened (before its header names the room). RESOURCE_EXHAUSTED when
  // max_open calls are open already.
  grpc::Status Open();
  void Close();  // the call ended (once per successful Open)

  // The header named `room` and will write `upload_key` (empty for streams): checks the room's
  // limit, the writer, the disk and the queue (with `queued` jobs in the store).
  // ABORTED when another open call writes the same upload.
  grpc::Status Admit(const std::string& room, const std::string& upload_key, int64_t queued);
  // The admitted upload of `room` created its job (or will not): it no longer reserves a
  // queue place.
  void Queued(const std::string& room);
  // The call ended: releases the room's place and the writer that Admit took.
  void Release(const std::string& room, const std::string& upload_key);

  // RESOURCE_EXHAUSTED naming the disk when free space, less what open streams have claimed,
  // is under the reserve.
  grpc::Status CheckDisk() const;
  // An open stream holds `*held` bytes of frames in memory that its spool file will take (it
  // writes whole blocks, up to 8 MiB, after the batches that filled them were admitted) and
  // asks to hold `claim_bytes`: RESOURCE_EXHAUSTED when that, with every other stream's claim,
  // would take free space under the reserve; else *held becomes claim_bytes. Concurrent
  // streams so cannot each pass the check and then write their blocks into the reserve.
  grpc::Status ClaimStreamBytes(uint64_t* held, uint64_t claim_bytes);
  void ReleaseStreamBytes(uint64_t* held);  // *held becomes 0
  uint64_t StreamClaims() const;            // the open streams' claims together
  // RESOURCE_EXHAUSTED when `need_bytes` more (with the streams' claims) would take free space
  // under the reserve: an upload that declares its size is refused at its header, before a
  // byte is spooled.
  grpc::Status CheckFits(uint64_t need_bytes) const;

 private:
  AdmissionLimits limits_;
  mutable std::mutex mu_;
  int open_ = 0;
  int64_t in_flight_ = 0;  // admitted uploads that have not created their job yet
  // The same by room: one room's uploads in progress may reserve at most half the queue
  // (RoomQueueShare), so header-only uploads of one room cannot fill it for every room.
  std::map<std::string, int64_t> in_flight_per_room_;
  std::map<std::string, int> per_room_;
  std::set<std::string> writers_;
  uint64_t stream_claims_ = 0;  // under mu_: the sum of the open streams' claims
};

// Admission held by one call: releases on destruction whatever it still holds.
class AdmissionTicket {
 public:
  explicit AdmissionTicket(UploadAdmission& a) : a_(a) {}
  ~AdmissionTicket() { Reset(); }
  AdmissionTicket(const AdmissionTicket&) = delete;
  AdmissionTicket& operator=(const AdmissionTicket&) = delete;

  grpc::Status Open();
  grpc::Status Admit(const std::string& room, const std::string& upload_key, int64_t queued);
  void Queued();  // the job exists: stop reserving a queue place
  void Reset();   // the call ended

 private:
  UploadAdmission& a_;
  bool open_ = false, admitted_ = false, reserving_ = false;
  std::string room_, key_;
};

// One stream's claim on the disk (UploadAdmission::ClaimStreamBytes), given back on destruction.
class StreamDiskClaim {
 public:
  explicit StreamDiskClaim(UploadAdmission& a) : a_(a) {}
  ~StreamDiskClaim() { Release(); }
  StreamDiskClaim(const StreamDiskClaim&) = delete;
  StreamDiskClaim& operator=(const StreamDiskClaim&) = delete;

  // The stream now holds `bytes` that its spool file has yet to take.
  grpc::Status Claim(uint64_t bytes) { return a_.ClaimStreamBytes(&held_, bytes); }
  void Release() {
    if (held_ != 0) a_.ReleaseStreamBytes(&held_);
  }

 private:
  UploadAdmission& a_;
  uint64_t held_ = 0;
};

}  // namespace mocapnoise::server
