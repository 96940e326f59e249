// The room-check gauges of /metrics (Metrics::SetRoomCheck) and the fingerprint key they are
// labelled by (SplitFingerprintKey): exactly the names the Prometheus rules use, bounded label
// values, and a room's series replaced by its next check.

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <memory>
#include <regex>
#include <sstream>
#include <string>

#include "baseline_members.h"
#include "metrics.h"
#include "room_baseline.h"

namespace mocapnoise::server {
namespace {

// The number of series of `name` in a scrape, and the value of the one with `labels`.
int Series(const std::string& scrape, const std::string& name) {
  int n = 0;
  std::regex line("^" + name + "\\{");
  for (size_t at = 0; at < scrape.size();) {
    const size_t end = scrape.find('\n', at);
    if (std::regex_search(scrape.substr(at, end - at), line)) ++n;
    at = end == std::string::npos ? scrape.size() : end + 1;
  }
  return n;
}

bool Has(const std::string& scrape, const std::string& series_and_value) {
  return scrape.find("\n" + series_and_value + "\n") != std::string::npos;
}

TEST(FingerprintKey, SplitsKindEstimatorAndTau) {
  std::string kind, estimator, tau;
  ASSERT_TRUE(SplitFingerprintKey("x adev@1s", &kind, &estimator, &tau));
  EXPECT_EQ(kind, "x");
  EXPECT_EQ(estimator, "adev");
  EXPECT_EQ(tau, "1s");
  ASSERT_TRUE(SplitFingerprintKey("dist(M1, M2) adev@tau0", &kind, &estimator, &tau));
  EXPECT_EQ(kind, "dist(M1, M2)") << "a kind with a space";
  EXPECT_EQ(tau, "tau0");
  for (const char* bad : {"", "x", "x adev", "adev@1s", "x @1s", "x adev@", " adev@1s"}) {
    EXPECT_FALSE(SplitFingerprintKey(bad, &kind, &estimator, &tau)) << "'" << bad << "'";
  }
}

TEST(RoomMetrics, LatestCheckOfConfiguredRoomsOnly) {
  Metrics m;
  m.SetCheckRooms({"room-a", "room-b"});
  m.SetRoomCheck("room-a", {1,
                            1000,
                            2,
                            5.38,
                            {{"x", "adev", "tau0", 0.0192, 7.37, 4.86},
                             {"x", "adev", "1s", 0.016, 4.3, 3.6}}});
  m.SetRoomCheck("made-up", {1, 1000, 2, 5.0, {{"x", "adev", "tau0", 1, 1, 1}}});
  std::string s = m.Scrape();
  EXPECT_TRUE(Has(s, "mocapnoise_room_check_verdict{room=\"room-a\"} 2")) << s;
  EXPECT_TRUE(Has(s, "mocapnoise_room_check_alert_t{room=\"room-a\"} 5.38")) << s;
  EXPECT_TRUE(Has(s,
                  "mocapnoise_room_check_t{estimator=\"adev\",kind=\"x\",room=\"room-a\","
                  "tau=\"tau0\"} 7.37"))
      << s;
  EXPECT_TRUE(Has(s,
                  "mocapnoise_room_check_ewma_t{estimator=\"adev\",kind=\"x\",room=\"room-a\","
                  "tau=\"1s\"} 3.6"))
      << s;
  EXPECT_TRUE(Has(s,
                  "mocapnoise_room_fingerprint_mm{estimator=\"adev\",kind=\"x\","
                  "room=\"room-a\",tau=\"tau0\"} 0.0192"))
      << s;
  EXPECT_EQ(s.find("made-up"), std::string::npos) << "a room outside --tokens adds no series";
  EXPECT_EQ(Series(s, "mocapnoise_room_check_t"), 2);

  // The next check replaces the room's series: a value it lacks is gone.
  m.SetRoomCheck("room-a", {2, 1010, 0, 5.1, {{"y", "adev", "10s", 0.001, -0.5, 0.2}}});
  s = m.Scrape();
  EXPECT_TRUE(Has(s, "mocapnoise_room_check_verdict{room=\"room-a\"} 0")) << s;
  EXPECT_EQ(Series(s, "mocapnoise_room_check_t"), 1);
  EXPECT_EQ(Series(s, "mocapnoise_room_check_ewma_t"), 1);
  EXPECT_EQ(Series(s, "mocapnoise_room_fingerprint_mm"), 1);
  EXPECT_EQ(s.find("mocapnoise_room_check_t{estimator=\"adev\",kind=\"x\",room=\"room-a\","
                   "tau=\"tau0\"}"),
            std::string::npos)
      << s;
}

TEST(RoomMetrics, WithoutTokensTheRoomsAndValuesAreBounded) {
  Metrics m;
  std::vector<Metrics::CheckedGauge> many;
  for (size_t k = 0; k < 2 * Metrics::kMaxCheckKeys; ++k) {
    many.push_back({"col" + std::to_string(k), "adev", "1s", 1, 0, 0});
  }
  for (size_t r = 0; r < 2 * Metrics::kMaxCheckRooms; ++r) {
    m.SetRoomCheck("room" + std::to_string(r), {1, 1000, 1, 5, many});
  }
  const std::string s = m.Scrape();
  EXPECT_EQ(Series(s, "mocapnoise_room_check_verdict"), static_cast<int>(Metrics::kMaxCheckRooms));
  EXPECT_EQ(Series(s, "mocapnoise_room_check_t"),
            static_cast<int>(Metrics::kMaxCheckRooms * Metrics::kMaxCheckKeys));
  m.SetRoomCheck("room0", {2, 1010, 2, 5, many});  // a room already shown keeps being updated
  EXPECT_TRUE(Has(m.Scrape(), "mocapnoise_room_check_verdict{room=\"room0\"} 2"));
}

// Issue 13 (outside tester, 10): the rooms beyond kMaxCheckRooms were dropped in silence. Each
// is logged once, naming the room, the limit and --tokens.
TEST(RoomMetrics, ARoomLeftOutIsLoggedOnce) {
  std::ostringstream log;
  auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(log);
  const std::shared_ptr<spdlog::logger> before = spdlog::default_logger();
  spdlog::set_default_logger(std::make_shared<spdlog::logger>("test", sink));
  Metrics m;
  for (size_t r = 0; r < Metrics::kMaxCheckRooms + 2; ++r) {
    for (int again = 0; again < 3; ++again) {
      m.SetRoomCheck("room" + std::to_string(r), {1, 1000, 1, 5, {{"x", "adev", "1s", 1, 0, 0}}});
    }
  }
  spdlog::set_default_logger(before);
  const std::string text = log.str();
  const std::string first = "room" + std::to_string(Metrics::kMaxCheckRooms);
  EXPECT_EQ(text.find("room63 "), std::string::npos) << text;
  for (const std::string& room : {first, "room" + std::to_string(Metrics::kMaxCheckRooms + 1)}) {
    const size_t at = text.find("room " + room + " has no room-check gauges");
    ASSERT_NE(at, std::string::npos) << text;
    EXPECT_EQ(text.find("room " + room + " has", at + 1), std::string::npos) << "once: " << text;
  }
  EXPECT_NE(text.find("without --tokens only the first 64 rooms checked get them"),
            std::string::npos)
      << text;
}

// An outside tester's find: an alerted job followed within the rules' `for:` by another job of
// the room (or by an older job that finished later) lost the alert. The latest gauges follow
// the newest job id, and the newest alert is kept beside them until a newer alert replaces it.
TEST(RoomMetrics, AnAlertOutlivesTheJobsCheckedAfterIt) {
  Metrics m;
  m.SetCheckRooms({"room-a"});
  m.SetRoomCheck("room-a", {92,
                            5000,
                            2,
                            5.0,
                            {{"x", "adev", "tau0", 0.02, 7.5, 2.0},
                             {"z", "adev", "10s", 0.01, 1.0, 5.5},
                             {"y", "adev", "1s", 0.01, 4.9, 1.0}}});
  // jobs/91 was queued earlier and finishes later: it is not the room's latest job.
  m.SetRoomCheck("room-a", {91, 5001, 0, 5.0, {{"x", "adev", "tau0", 0.01, 0.1, 0.1}}});
  std::string s = m.Scrape();
  EXPECT_TRUE(Has(s, "mocapnoise_room_check_verdict{room=\"room-a\"} 2")) << s;
  EXPECT_TRUE(Has(s, "mocapnoise_room_last_alert_timestamp_seconds{room=\"room-a\"} 5000")) << s;
  // Only the values over alert_t, each with max(t, EWMA t).
  EXPECT_EQ(Series(s, "mocapnoise_room_last_alert_t"), 2) << s;
  EXPECT_TRUE(Has(s,
                  "mocapnoise_room_last_alert_t{estimator=\"adev\",kind=\"z\",room=\"room-a\","
                  "tau=\"10s\"} 5.5"))
      << s;
  EXPECT_TRUE(Has(s, "mocapnoise_room_checks_total{room=\"room-a\",verdict=\"alert\"} 1")) << s;
  EXPECT_TRUE(Has(s, "mocapnoise_room_checks_total{room=\"room-a\",verdict=\"ok\"} 1")) << s;
  // Every verdict's counter exists from 0, so Prometheus' increase() sees the first check.
  EXPECT_TRUE(Has(s, "mocapnoise_room_checks_total{room=\"room-a\",verdict=\"warn\"} 0")) << s;

  // A newer good job is the latest; the alert stays until a newer alert.
  m.SetRoomCheck("room-a", {93, 5002, 0, 5.0, {{"x", "adev", "tau0", 0.01, 0.2, 0.1}}});
  s = m.Scrape();
  EXPECT_TRUE(Has(s, "mocapnoise_room_check_verdict{room=\"room-a\"} 0")) << s;
  EXPECT_EQ(Series(s, "mocapnoise_room_last_alert_t"), 2) << s;
  m.SetRoomCheck("room-a", {94, 5003, 2, 5.0, {{"y", "adev", "tau0", 0.03, 9.0, 1.0}}});
  s = m.Scrape();
  EXPECT_TRUE(Has(s, "mocapnoise_room_last_alert_timestamp_seconds{room=\"room-a\"} 5003")) << s;
  EXPECT_EQ(Series(s, "mocapnoise_room_last_alert_t"), 1) << s;
  EXPECT_TRUE(Has(s, "mocapnoise_room_checks_total{room=\"room-a\",verdict=\"alert\"} 2")) << s;

  // A re-analysis of jobs/94's recording is the room's latest check, but neither a new alert
  // nor a new check (an outside tester's find: re-analyses counted as alerts in increase()).
  Metrics::RoomCheckGauges repeat{95, 5004, 2, 5.0, {{"y", "adev", "tau0", 0.03, 9.0, 1.0}}};
  repeat.repeat = true;
  m.SetRoomCheck("room-a", repeat);
  s = m.Scrape();
  EXPECT_TRUE(Has(s, "mocapnoise_room_check_verdict{room=\"room-a\"} 2")) << s;
  EXPECT_TRUE(Has(s, "mocapnoise_room_last_alert_timestamp_seconds{room=\"room-a\"} 5003")) << s;
  EXPECT_TRUE(Has(s, "mocapnoise_room_checks_total{room=\"room-a\",verdict=\"alert\"} 2")) << s;

  // Restoring at start sets the gauges without counting a check.
  Metrics restored;
  restored.SetRoomCheck("room-b", {7, 100, 2, 5.0, {{"x", "adev", "1s", 0.02, 6, 1}}},
                        /*counted=*/false);
  s = restored.Scrape();
  EXPECT_TRUE(Has(s, "mocapnoise_room_last_alert_timestamp_seconds{room=\"room-b\"} 100")) << s;
  EXPECT_TRUE(Has(s, "mocapnoise_room_checks_total{room=\"room-b\",verdict=\"alert\"} 0")) << s;
}

// Baselines stored before the keys named their estimator said "adev" for any estimator: read
// back, their keys name the baseline's estimator, so a check's new keys ("x mdev@1s") match.
TEST(FingerprintKey, OldStoredBaselinesNameTheirEstimator) {
  for (const char* estimator : {"oadev", "mdev", "adev"}) {
    pb::Baseline stored;
    stored.set_estimator(estimator);
    for (const char* key : {"x adev@tau0", "dist(M1, M2) adev@1s", "z adev@100s"}) {
      stored.add_values()->set_key(key);
    }
    BaselineRecord record;
    record.room = "a";
    record.name = "old";
    record.body = stored.SerializeAsString();
    const pb::Baseline b = BaselineToProto(record, true);
    ASSERT_EQ(b.values_size(), 3);
    const std::string e = estimator;
    EXPECT_EQ(b.values(0).key(), "x " + e + "@tau0");
    EXPECT_EQ(b.values(1).key(), "dist(M1, M2) " + e + "@1s");
    EXPECT_EQ(b.values(2).key(), "z " + e + "@100s");
    std::string kind, named, tau;
    ASSERT_TRUE(SplitFingerprintKey(b.values(1).key(), &kind, &named, &tau));
    EXPECT_EQ(named, e);
  }
  // Keys that already name their estimator stay as they are.
  EXPECT_EQ(CurrentKey("x mdev@1s", "mdev"), "x mdev@1s");
  EXPECT_EQ(CurrentKey("x oadev@1s", "oadev"), "x oadev@1s");
}

}  // namespace
}  // namespace mocapnoise::server
