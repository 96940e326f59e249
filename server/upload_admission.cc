#include "upload_admission.h"

#include <algorithm>
#include <cstdio>
#include <string>

#include "disk_reserve.h"

namespace mocapnoise::server {

using grpc::Status;
using grpc::StatusCode;

int64_t RoomQueueShare(int64_t max_queued) { return std::max<int64_t>(1, max_queued / 2); }

Status UploadAdmission::Open() {
  std::lock_guard lock(mu_);
  if (open_ >= limits_.max_open) {
    return {StatusCode::RESOURCE_EXHAUSTED,
            std::to_string(open_) +
                " uploads and streams are open (the server's limit, --max-uploads); retry later"};
  }
  ++open_;
  return Status::OK;
}

void UploadAdmission::Close() {
  std::lock_guard lock(mu_);
  --open_;
}

namespace {

// MiB with one decimal, as `df -m` would round it rather than to whole MiB down.
std::string MiB(uint64_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", static_cast<double>(bytes) / (1 << 20));
  return buf;
}

}  // namespace

// The free figure is statvfs's f_bavail, what df shows as available (the reserve file the
// server holds, disk-reserve, is already taken from it).
Status UploadAdmission::CheckDisk() const {
  const std::optional<uint64_t> free_bytes =
      FreeDiskBytes(limits_.data_dir);  // unknown: writes say
  const uint64_t claimed = StreamClaims();
  if (free_bytes && *free_bytes < limits_.min_free_disk_bytes + claimed) {
    return {StatusCode::RESOURCE_EXHAUSTED,
            "the server's disk is nearly full (" + MiB(*free_bytes) + " MiB free" +
                (claimed ? ", " + MiB(claimed) + " MiB of it promised to open streams" : "") +
                ", it keeps " + MiB(limits_.min_free_disk_bytes) +
                " MiB for job results, --min-free-disk-mb); new uploads are refused until space "
                "is freed, reads still work"};
  }
  return Status::OK;
}

Status UploadAdmission::ClaimStreamBytes(uint64_t* held, uint64_t claim_bytes) {
  const std::optional<uint64_t> free_bytes = FreeDiskBytes(limits_.data_dir);
  std::lock_guard lock(mu_);
  const uint64_t others = stream_claims_ - *held;
  if (claim_bytes > *held && free_bytes &&
      *free_bytes < limits_.min_free_disk_bytes + others + claim_bytes) {
    return {StatusCode::RESOURCE_EXHAUSTED,
            "the server's disk is nearly full (" + MiB(*free_bytes) + " MiB free; open streams " +
                "will write " + MiB(others + claim_bytes) + " MiB of frames they hold; it keeps " +
                MiB(limits_.min_free_disk_bytes) +
                " MiB for job results, --min-free-disk-mb); stream again once space is freed"};
  }
  stream_claims_ = others + claim_bytes;
  *held = claim_bytes;
  return Status::OK;
}

uint64_t UploadAdmission::StreamClaims() const {
  std::lock_guard lock(mu_);
  return stream_claims_;
}

void UploadAdmission::ReleaseStreamBytes(uint64_t* held) {
  std::lock_guard lock(mu_);
  stream_claims_ -= *held;
  *held = 0;
}

Status UploadAdmission::CheckFits(uint64_t need_bytes) const {
  const std::optional<uint64_t> free_bytes = FreeDiskBytes(limits_.data_dir);
  if (free_bytes && need_bytes + limits_.min_free_disk_bytes + StreamClaims() > *free_bytes) {
    return {StatusCode::RESOURCE_EXHAUSTED,
            "the upload needs " + MiB(need_bytes) + " MiB, the server's disk has " +
                MiB(*free_bytes) + " MiB free and keeps " + MiB(limits_.min_free_disk_bytes) +
                " MiB for job results (--min-free-disk-mb); send it once space is freed"};
  }
  return Status::OK;
}

Status UploadAdmission::Admit(const std::string& room, const std::string& upload_key,
                              int64_t queued) {
  if (Status st = CheckDisk(); !st.ok()) return st;
  std::lock_guard lock(mu_);
  if (per_room_[room] >= limits_.max_open_per_room) {
    return {StatusCode::RESOURCE_EXHAUSTED,
            "room '" + room + "' has " + std::to_string(per_room_[room]) +
                " uploads and streams open (the limit, --max-uploads-per-room); retry later"};
  }
  if (!upload_key.empty() && writers_.count(upload_key)) {
    return {StatusCode::ABORTED,
            "another call is writing this upload_id right now; wait for it to end (then resume "
            "from GetUpload's committed_bytes) or use a new upload_id"};
  }
  const int64_t share = RoomQueueShare(limits_.max_queued);
  if (auto it = in_flight_per_room_.find(room);
      it != in_flight_per_room_.end() && it->second >= share) {
    return {StatusCode::RESOURCE_EXHAUSTED,
            "room '" + room + "' has " + std::to_string(it->second) +
                " uploads in progress holding queue places, its share (half of --max-queued " +
                std::to_string(limits_.max_queued) + "); retry when one of them has finished"};
  }
  if (queued + in_flight_ >= limits_.max_queued) {
    return {StatusCode::RESOURCE_EXHAUSTED,
            "the queue is full (" + std::to_string(queued) + " jobs waiting, " +
                std::to_string(in_flight_) +
                " more being uploaded); retry in a minute, or raise --max-queued"};
  }
  ++per_room_[room];
  ++in_flight_;
  ++in_flight_per_room_[room];
  if (!upload_key.empty()) writers_.insert(upload_key);
  return Status::OK;
}

void UploadAdmission::Queued(const std::string& room) {
  std::lock_guard lock(mu_);
  --in_flight_;
  if (--in_flight_per_room_[room] <= 0) in_flight_per_room_.erase(room);
}

void UploadAdmission::Release(const std::string& room, const std::string& upload_key) {
  std::lock_guard lock(mu_);
  if (--per_room_[room] <= 0) per_room_.erase(room);
  if (!upload_key.empty()) writers_.erase(upload_key);
}

Status AdmissionTicket::Open() {
  Status st = a_.Open();
  open_ = st.ok();
  return st;
}

Status AdmissionTicket::Admit(const std::string& room, const std::string& upload_key,
                              int64_t queued) {
  Status st = a_.Admit(room, upload_key, queued);
  if (st.ok()) {
    admitted_ = reserving_ = true;
    room_ = room;
    key_ = upload_key;
  }
  return st;
}

void AdmissionTicket::Queued() {
  if (reserving_) a_.Queued(room_);
  reserving_ = false;
}

void AdmissionTicket::Reset() {
  Queued();
  if (admitted_) a_.Release(room_, key_);
  admitted_ = false;
  if (open_) a_.Close();
  open_ = false;
}

}  // namespace mocapnoise::server
