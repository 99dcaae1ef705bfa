// In-process tests: the Cyclone configuration string, participant creation, errors.

#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test_support.hpp"
#include "transport/clock.hpp"
#include "transport/endpoint.hpp"
#include "transport/participant.hpp"
#include "transport/topics.hpp"
#include "transport/transport_error.hpp"
#include "transport/transport_options.hpp"

namespace dofc::transport {
namespace {

using test_support::After;
using test_support::UniqueOptions;
using namespace std::chrono_literals;

TEST(TransportConfigTest, LoopbackXmlNamesLoopbackAndParses) {
  TransportOptions options = UniqueOptions("xml");
  const std::string xml = BuildDomainConfig(options);
  EXPECT_NE(xml.find("<NetworkInterface address=\"127.0.0.1\"/>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<Peer address=\"127.0.0.1\"/>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<ParticipantIndex>auto</ParticipantIndex>"), std::string::npos) << xml;
  EXPECT_NE(xml.find(fmt::format("<MaxAutoParticipantIndex>{}</MaxAutoParticipantIndex>",
                                 kMaxAutoParticipantIndex)),
            std::string::npos)
      << xml;

  // Cyclone parses it: the domain and participant are created.
  Participant participant(options);
  EXPECT_GT(participant.handle(), 0);
  EXPECT_GT(participant.publisher(), 0);
  EXPECT_GT(participant.subscriber(), 0);
  EXPECT_EQ(participant.domain_id(), options.domain_id);
  EXPECT_EQ(participant.partition(), options.partition);
}

TEST(TransportConfigTest, HostConfigBindsOneAddressWithUnicastPeers) {
  const std::string xml = HostConfigXml("10.1.2.3", {"10.1.2.4", "10.1.2.5"});
  EXPECT_NE(xml.find("<NetworkInterface address=\"10.1.2.3\"/>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<Peers><Peer address=\"10.1.2.4\"/><Peer address=\"10.1.2.5\"/></Peers>"),
            std::string::npos)
      << xml;
  EXPECT_NE(xml.find(fmt::format("<MaxAutoParticipantIndex>{}</MaxAutoParticipantIndex>",
                                 kMaxHostParticipantIndex)),
            std::string::npos);
  // The loopback configuration is the same document for 127.0.0.1.
  EXPECT_EQ(BuildDomainConfig(UniqueOptions("host")),
            HostConfigXml("127.0.0.1", {"127.0.0.1"}, kMaxAutoParticipantIndex));
  try {
    HostConfigXml("10.1.2", {});
    ADD_FAILURE() << "accepted a bad address";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'10.1.2' is not an IPv4 address"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(HostConfigXml("10.1.2.3", {"peer.example"}), std::invalid_argument);
}

TEST(TransportConfigTest, MissingSecurityMaterialNamesTheFileAndTheFix) {
  try {
    SecurityFilesFor("/nonexistent/sec", "sa-2");
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("create it with 'dofc security init /nonexistent/sec'"),
              std::string::npos)
        << e.what();
  }
}

TEST(TransportConfigTest, ExtraXmlIsAppendedAndApplied) {
  TransportOptions options = UniqueOptions("extra");
  options.config_xml = "<Tracing><Verbosity>warning</Verbosity></Tracing>";
  const std::string xml = BuildDomainConfig(options);
  EXPECT_TRUE(xml.ends_with(",<Tracing><Verbosity>warning</Verbosity></Tracing>")) << xml;
  EXPECT_NO_THROW(Participant{options});
}

TEST(TransportConfigTest, BadXmlThrowsNamingTheCall) {
  TransportOptions options = UniqueOptions("bad");
  options.config_xml = "<NoSuchElement/>";
  try {
    Participant participant(options);
    FAIL() << "expected TransportError";
  } catch (const TransportError& e) {
    EXPECT_NE(std::string(e.what()).find("dds_create_domain(domain "), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("DDS_RETCODE_ERROR"), std::string::npos) << e.what();
  }
}

TEST(TransportConfigTest, DomainIdTooLargeThrows) {
  TransportOptions options = UniqueOptions("big");
  options.domain_id = kMaxDomainId + 1;
  EXPECT_THROW(Participant{options}, TransportError);
}

TEST(TransportConfigTest, NonLoopbackHonoursCycloneddsUri) {
  const char* saved = std::getenv("CYCLONEDDS_URI");
  const std::string saved_value = saved ? saved : "";
  setenv("CYCLONEDDS_URI", "file:///etc/dofc-test.xml", 1);
  TransportOptions options;
  options.loopback = false;
  options.config_xml = "<Tracing/>";
  EXPECT_EQ(BuildDomainConfig(options), "file:///etc/dofc-test.xml,<Tracing/>");
  options.loopback = true;  // loopback ignores the environment: tests stay isolated
  EXPECT_EQ(BuildDomainConfig(options).find("file:///"), std::string::npos);
  unsetenv("CYCLONEDDS_URI");
  options.loopback = false;
  options.config_xml.clear();
  EXPECT_EQ(BuildDomainConfig(options), "");
  if (saved) setenv("CYCLONEDDS_URI", saved_value.c_str(), 1);
}

TEST(TransportConfigTest, ParticipantsShareADomainAndMove) {
  TransportOptions a = UniqueOptions("share-a");
  TransportOptions b = a;
  b.partition += "-b";
  Participant first(a);
  Participant second(b);  // same domain, same config: shared, refcounted
  Participant moved(std::move(first));
  EXPECT_EQ(first.handle(), 0);  // NOLINT(bugprone-use-after-move): documented state
  EXPECT_GT(moved.handle(), 0);

  TransportOptions other = a;
  other.config_xml = "<Tracing/>";
  EXPECT_THROW(Participant{other}, TransportError);  // same domain, different config

  // A writer and reader of one topic in one process and partition see each other.
  Writer<dofc_wire_SensorSample> writer(moved);
  Reader<dofc_wire_SensorSample> reader(moved);
  Reader<dofc_wire_SensorSample> elsewhere(second);  // other partition
  ASSERT_TRUE(WaitForMatched(writer, 1, After(5s)));
  ASSERT_TRUE(WaitForMatched(reader, 1, After(5s)));
  dofc_wire_SensorSample s{3, 42, NowRealtimeNs(), 0.5, -0.25};
  ASSERT_EQ(writer.Write(s), DDS_RETCODE_OK);
  ASSERT_EQ(writer.WaitForAcks(5s), DDS_RETCODE_OK);
  std::vector<dofc_wire_SensorSample> got;
  ASSERT_EQ(reader.Take(got, 10), 1u);
  EXPECT_EQ(got[0].station, 3u);
  EXPECT_EQ(got[0].step, 42);
  EXPECT_EQ(got[0].rate, 0.5);
  EXPECT_EQ(elsewhere.Matched(), 0u);
  EXPECT_EQ(elsewhere.Take(got, 10), 0u);
  EXPECT_EQ(writer.Matched(), 1u);
}

// The history depth of an endpoint's QoS, read back from Cyclone.
int32_t HistoryDepth(dds_entity_t entity) {
  Qos q;
  EXPECT_EQ(dds_get_qos(entity, q.get()), DDS_RETCODE_OK);
  dds_history_kind_t kind{};
  int32_t depth = 0;
  EXPECT_TRUE(dds_qget_history(q.get(), &kind, &depth));
  EXPECT_EQ(kind, DDS_HISTORY_KEEP_LAST);
  return depth;
}

// Status readers keep kStatusReaderHistoryDepth per node name (WireTopic's ReaderQos), the
// writers one; a topic without a reader QoS of its own reads with its default.
TEST(TransportConfigTest, StatusReadersKeepMoreThanTheWriters) {
  Participant p(UniqueOptions("reader-qos"));
  Reader<dofc_wire_NodeStatus> status_reader(p);
  Writer<dofc_wire_NodeStatus> status_writer(p);
  Reader<dofc_wire_SensorSample> sensor_reader(p);
  EXPECT_EQ(HistoryDepth(status_reader.handle()), kStatusReaderHistoryDepth);
  EXPECT_EQ(HistoryDepth(status_writer.handle()), 1);
  EXPECT_EQ(HistoryDepth(sensor_reader.handle()), kCycleHistoryDepth);
}

TEST(TransportConfigTest, QosParametersAreChecked) {
  EXPECT_THROW(SensorQos(0), std::invalid_argument);
  EXPECT_THROW(PlantStateQos(-1), std::invalid_argument);
  EXPECT_THROW(StatusQos(0ns), std::invalid_argument);
  EXPECT_NO_THROW(GainQos());
}

TEST(TransportConfigTest, RetcodeNames) {
  EXPECT_EQ(RetcodeName(DDS_RETCODE_BAD_PARAMETER), "DDS_RETCODE_BAD_PARAMETER");
  EXPECT_EQ(RetcodeName(DDS_RETCODE_TIMEOUT), "DDS_RETCODE_TIMEOUT");
  try {
    CheckDds(DDS_RETCODE_BAD_PARAMETER, "dds_create_topic", kSensorTopic);
    FAIL();
  } catch (const TransportError& e) {
    EXPECT_STREQ(e.what(), "dds_create_topic(dofc/sensor): DDS_RETCODE_BAD_PARAMETER");
  }
  EXPECT_EQ(CheckDds(5, "x", "y"), 5);
}

TEST(TransportClockTest, ClocksAdvance) {
  const int64_t r0 = NowRealtimeNs();
  const int64_t m0 = NowMonotonicNs();
  EXPECT_GT(r0, 1'600'000'000'000'000'000);  // after 2020
  EXPECT_GE(NowMonotonicNs(), m0);
  EXPECT_NEAR(static_cast<double>(NowRealtimeNs()), static_cast<double>(dds_time()), 1e8);
}

}  // namespace
}  // namespace dofc::transport
