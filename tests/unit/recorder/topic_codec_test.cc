// dofc/status payloads recorded with `--encoding cdr` before NodeStatus gained `progress`.
#include "recorder/topic_codec.hpp"

#include <dds/dds.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "transport/topics.hpp"

namespace dofc::recorder {
namespace {

std::vector<uint8_t> FromHex(const std::string& hex) {
  std::vector<uint8_t> out;
  for (size_t i = 0; i + 1 < hex.size(); i += 2) {
    out.push_back(static_cast<uint8_t>(std::stoi(hex.substr(i, 2), nullptr, 16)));
  }
  return out;
}

// The 12 dofc/status samples of a 10-step lockstep run recorded by main at fe4ac9b (the last
// commit before NodeStatus.progress), exported from its recording.mcap with @mcap/core: XCDR1
// little-endian, each ending after `detail` (and the encapsulation's end padding).
const char* const kLegacyStatuses[] = {
    "000100030c000000636f6f7264696e61746f72005b730000010000000000000000000000010000000000"
    "0000d40955f82523f4182500000032206761696e20726f77732c203220636f6e74696e67656e63696573"
    "20696e2033206d7300000000",
    "000100030500000073612d32000000005c73000000000000000000000000000000000000000000000000"
    "0000c2c973fc2523f4181500000077616974696e6720666f72206761696e20726f7700000000",
    "000100030500000073612d39000000005d73000000000000000000000000000000000000000000000000"
    "0000bf2119fd2523f4181500000077616974696e6720666f72206761696e20726f7700000000",
    "0001000206000000706c616e740000005e73000000000000000000000000000000000000000000000000"
    "0000a85d8cfd2523f4181200000077616974696e6720666f72207061697273000000",
    "000100020500000073612d32000000005c73000001000000000000000000000000000000010000000000"
    "0000f63151fe2523f418120000006761696e20726f77207265636569766564000000",
    "000100020500000073612d39000000005d73000001000000000000000000000000000000010000000000"
    "00007dfc60fe2523f418120000006761696e20726f77207265636569766564000000",
    "0001000306000000706c616e740000005e73000002000000000000000000000000000000000000000000"
    "000067b2aa052623f418090000006c6f636b7374657000000000",
    "0001000006000000706c616e740000005e73000002000000000000000000000000000000010000000000"
    "00002667d4052623f4186c0000007b2265223a312e333132363535333439323736363933352c226c6174"
    "3530223a3835302e393433352c226c61743939223a313235392e353139352c226c61745f73616d706c65"
    "73223a322c226c617465223a302c226d697373696e67223a302c227374657073223a31307d00",
    "0001000306000000706c616e740000005e73000003000000000000000a00000000000000000000000000"
    "0000ce68c0112623f4180900000066696e697368656400000000",
    "000100030c000000636f6f7264696e61746f72005b730000030000000000000000000000010000000000"
    "00006c66c4112623f4180100000000000000",
    "000100030500000073612d32000000005c73000003000000000000000000000000000000010000000000"
    "00002787d1112623f4181d000000636f6d6d616e64732031302068656c6420302064726f707065642030"
    "00000000",
    "000100030500000073612d39000000005d73000003000000000000000000000000000000010000000000"
    "0000528fd7112623f4181d000000636f6d6d616e64732031302068656c6420302064726f707065642030"
    "00000000"};

TEST(TopicCodec, StatusesRecordedBeforeProgressDecodeWithoutIt) {
  int plant_statuses = 0;
  for (const char* hex : kLegacyStatuses) {
    SCOPED_TRACE(hex);
    const std::vector<uint8_t> bytes = FromHex(hex);
    dofc_wire_NodeStatus s{};
    ASSERT_NO_THROW(DecodeCdr(&dofc_wire_NodeStatus_desc, bytes.data(), bytes.size(), &s));
    const std::string name = s.name;
    EXPECT_TRUE(name == "plant" || name == "coordinator" || name == "recorder" ||
                name.rfind("sa-", 0) == 0)
        << name;
    EXPECT_GE(s.state, dofc_wire_NODE_STARTING);
    EXPECT_LE(s.state, dofc_wire_NODE_FAILED);
    EXPECT_GT(s.pid, 0);
    EXPECT_EQ(s.progress.steps, 0);  // absent
    EXPECT_EQ(s.progress.energy, 0.0);
    EXPECT_EQ(s.progress.late, 0u);
    if (name == "plant") ++plant_statuses;
    dds_sample_free(&s, &dofc_wire_NodeStatus_desc, DDS_FREE_CONTENTS);
  }
  EXPECT_GT(plant_statuses, 0);
  // The codec's export takes them too (what `dofc bag export` calls).
  const TopicCodec* codec = FindTopic(transport::kStatusTopic);
  ASSERT_NE(codec, nullptr);
  const std::vector<uint8_t> first = FromHex(kLegacyStatuses[0]);
  EXPECT_NE(codec->ToMessage("cdr", first.data(), first.size()), nullptr);
}

TEST(TopicCodec, ALegacyStatusCutShortIsStillRefused) {
  for (const char* hex : kLegacyStatuses) {
    std::vector<uint8_t> bytes = FromHex(hex);
    bytes.resize(bytes.size() - 9);  // into `detail`
    dofc_wire_NodeStatus s{};
    try {
      DecodeCdr(&dofc_wire_NodeStatus_desc, bytes.data(), bytes.size(), &s);
      dds_sample_free(&s, &dofc_wire_NodeStatus_desc, DDS_FREE_CONTENTS);
      ADD_FAILURE() << "decoded " << hex;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr("dofc::wire::NodeStatus: CDR payload of"));
      EXPECT_THAT(e.what(), ::testing::HasSubstr("is truncated or invalid"));
    }
  }
}

}  // namespace
}  // namespace dofc::recorder
