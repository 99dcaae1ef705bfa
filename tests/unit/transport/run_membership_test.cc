// A plain run's readers admit only writers that carry the run's key in their USER_DATA
// (RunMembership): the decision against a fake directory of writers, the key's format and its
// environment variable, and once with real DDS entities (a keyed participant, one without a
// key and one with another run's key, on one domain and partition).
#include "transport/run_membership.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "test_support.hpp"
#include "transport/endpoint.hpp"
#include "transport/injecting_reader.hpp"
#include "transport/participant.hpp"
#include "transport/refusal_log.hpp"
#include "transport/run_key.hpp"
#include "transport/topics.hpp"
#include "transport/transport_error.hpp"

namespace dofc::transport {
namespace {

using test_support::After;
using test_support::Clock;
using test_support::UniqueOptions;
using ::testing::HasSubstr;
using namespace std::chrono_literals;

constexpr char kKey[] = "0123456789abcdef0123456789abcdef";
constexpr char kOtherKey[] = "fedcba9876543210fedcba9876543210";

// Writers the "reader" lists, with their user data; counts the look-ups.
struct FakeDirectory {
  std::map<dds_instance_handle_t, std::string> listed;
  int lookups = 0;
  RunMembership::Lookup AsLookup() {
    return [this](dds_instance_handle_t w, std::string* user_data) {
      ++lookups;
      const auto it = listed.find(w);
      if (it == listed.end()) return false;
      *user_data = it->second;
      return true;
    };
  }
};

TEST(RunMembership, AdmitsOnlyWritersWithTheRunsKey) {
  FakeDirectory dir;
  dir.listed = {{1, RunKeyUserData(kKey)},
                {2, ""},                           // no user data: a plain intruder
                {3, RunKeyUserData(kOtherKey)},    // another run's node
                {4, std::string(kKey)},            // the key without the prefix
                {5, RunKeyUserData(kKey) + "x"}};  // a longer value
  RunMembership m(kKey, dir.AsLookup());
  EXPECT_TRUE(m.enabled());
  EXPECT_EQ(m.Check(1), RefusalReason::kAccepted);
  for (dds_instance_handle_t w : {2, 3, 4, 5}) {
    EXPECT_EQ(m.Check(w), RefusalReason::kNotOfThisRun) << "writer " << w;
  }
  EXPECT_STREQ(ReasonName(RefusalReason::kNotOfThisRun), "foreign_writer");
}

TEST(RunMembership, LooksEachWriterUpOnceAndAnUndiscoveredOneAgain) {
  FakeDirectory dir;
  dir.listed = {{1, RunKeyUserData(kKey)}, {2, "dofc-run-key:nope"}};
  RunMembership m(kKey, dir.AsLookup());
  for (int i = 0; i < 100; ++i) {
    ASSERT_EQ(m.Check(1), RefusalReason::kAccepted);
    ASSERT_EQ(m.Check(2), RefusalReason::kNotOfThisRun);
  }
  EXPECT_EQ(dir.lookups, 2);  // one per writer, then the cached verdict
  EXPECT_EQ(m.lookups(), 2u);
  // A sample that overtook discovery: unknown, and not cached as foreign.
  EXPECT_EQ(m.Check(7), RefusalReason::kUnknownWriter);
  EXPECT_EQ(m.Check(7), RefusalReason::kUnknownWriter);
  EXPECT_EQ(dir.lookups, 4);
  dir.listed[7] = RunKeyUserData(kKey);  // discovery caught up
  EXPECT_EQ(m.Check(7), RefusalReason::kAccepted);
  EXPECT_EQ(m.Check(7), RefusalReason::kAccepted);
  EXPECT_EQ(dir.lookups, 5);
}

TEST(RunMembership, WithoutAKeyEveryWriterCounts) {
  FakeDirectory dir;
  RunMembership m("", dir.AsLookup());
  EXPECT_FALSE(m.enabled());
  EXPECT_EQ(m.Check(42), RefusalReason::kAccepted);
  EXPECT_EQ(dir.lookups, 0);
}

TEST(RunMembership, BeyondTheCacheWritersAreStillJudged) {
  FakeDirectory dir;
  for (dds_instance_handle_t w = 1; w <= RunMembership::kMaxCachedWriters + 10; ++w) {
    dir.listed[w] = "";
  }
  dir.listed[100000] = RunKeyUserData(kKey);
  RunMembership m(kKey, dir.AsLookup());
  for (dds_instance_handle_t w = 1; w <= RunMembership::kMaxCachedWriters + 10; ++w) {
    ASSERT_EQ(m.Check(w), RefusalReason::kNotOfThisRun);
  }
  EXPECT_EQ(m.Check(100000), RefusalReason::kAccepted);
  EXPECT_EQ(m.Check(100000), RefusalReason::kAccepted);
}

TEST(RunKey, FreshKeysAre128BitsOfHexAndDiffer) {
  std::set<std::string> keys;
  for (int i = 0; i < 16; ++i) {
    const std::string k = NewRunKey();
    EXPECT_TRUE(IsRunKey(k)) << k;
    EXPECT_EQ(k.size(), 32u);
    keys.insert(k);
  }
  EXPECT_EQ(keys.size(), 16u);
  EXPECT_FALSE(IsRunKey(""));
  EXPECT_FALSE(IsRunKey("0123456789abcdef"));
  EXPECT_FALSE(IsRunKey("0123456789abcdef0123456789abcdeg"));
  EXPECT_TRUE(IsRunKey("0123456789ABCDEF0123456789abcdef"));
}

// Restores the variable as it was.
class RunKeyEnvironment : public ::testing::Test {
 protected:
  void SetUp() override {
    if (const char* v = getenv(kRunKeyVariable)) saved_ = v;
  }
  void TearDown() override {
    if (saved_.empty()) {
      unsetenv(kRunKeyVariable);
    } else {
      setenv(kRunKeyVariable, saved_.c_str(), 1);
    }
  }
  std::string saved_;
};

TEST_F(RunKeyEnvironment, IsReadLowerCasedAndAMalformedOneNamesTheVariable) {
  unsetenv(kRunKeyVariable);
  EXPECT_FALSE(RunKeyFromEnvironment().has_value());
  setenv(kRunKeyVariable, "", 1);
  EXPECT_FALSE(RunKeyFromEnvironment().has_value());
  setenv(kRunKeyVariable, "0123456789ABCDEF0123456789ABCDEF", 1);
  EXPECT_EQ(RunKeyFromEnvironment().value(), "0123456789abcdef0123456789abcdef");
  setenv(kRunKeyVariable, "secret", 1);
  try {
    (void)RunKeyFromEnvironment();
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("DOFC_RUN_KEY"));
    EXPECT_THAT(e.what(), HasSubstr("6 characters"));
    EXPECT_THAT(e.what(), HasSubstr("32 hex digits"));
  }
}

TEST(RunMembership, ParticipantRefusesAMalformedKey) {
  TransportOptions o = UniqueOptions("badkey");
  o.run_key = "not-a-key";
  EXPECT_THROW(Participant p(o), TransportError);
}

dofc_wire_SensorSample Sensor(int64_t step, double rate) {
  dofc_wire_SensorSample s{};
  s.station = 2;
  s.step = step;
  s.rate = rate;
  return s;
}

// Real DDS: the run's node, a plain intruder and another run's node write sensor samples in one
// partition; a keyed reader takes only the run's, and counts the others as foreign_writer.
TEST(RunMembership, RealWritersOfOtherRunsAreRefusedAsForeign) {
  TransportOptions ours = UniqueOptions("membership");
  ours.run_key = kKey;
  TransportOptions plain = ours;
  plain.run_key.clear();
  TransportOptions other = ours;
  other.run_key = kOtherKey;
  Participant p(ours), q(plain), r(other);
  EXPECT_EQ(p.run_key(), kKey);
  Writer<dofc_wire_SensorSample> own(p), intruder(q), stale(r);
  InjectingReader<dofc_wire_SensorSample> reader(p, nullptr);
  RefusalLog log;
  reader.RequireRunMembership(p.run_key());
  reader.Validate(
      [](const dofc_wire_SensorSample&, dds_instance_handle_t) { return RefusalReason::kAccepted; },
      &log);
  for (auto* w : {&own, &intruder, &stale}) ASSERT_TRUE(WaitForMatched(*w, 1, After(20s)));
  // Let the reader list all three writers before they write (else: unknown_writer).
  const auto listed = After(20s);
  while (Clock::now() < listed) {
    dds_instance_handle_t handles[8];
    if (dds_get_matched_publications(reader.handle(), handles, 8) >= 3) break;
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_EQ(intruder.Write(Sensor(0, 99.0)), DDS_RETCODE_OK);
  ASSERT_EQ(stale.Write(Sensor(0, 98.0)), DDS_RETCODE_OK);
  ASSERT_EQ(own.Write(Sensor(0, 1.0)), DDS_RETCODE_OK);
  std::vector<dofc_wire_SensorSample> got, all;
  const auto deadline = After(10s);
  while (Clock::now() < deadline && all.size() + log.total() < 3) {
    reader.Take(got, 64, {0, 0});
    all.insert(all.end(), got.begin(), got.end());
    std::this_thread::sleep_for(2ms);
  }
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].rate, 1.0);
  EXPECT_EQ(log.count(kSensorTopic, RefusalReason::kNotOfThisRun), 2u) << log.Json().dump();
  ASSERT_NE(reader.membership(), nullptr);
  EXPECT_EQ(reader.membership()->lookups(), 3u);
}

}  // namespace
}  // namespace dofc::transport
