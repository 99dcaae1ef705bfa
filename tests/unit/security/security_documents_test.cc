// The governance and permissions documents `dofc security init` signs: who may publish what,
// and which topics are encrypted. (Cyclone accepting them is shown by tests/integration's
// secure runs.)
#include "security/security_documents.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

namespace dofc::nodes {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

const Grant& Find(const std::vector<Grant>& grants, const std::string& id) {
  for (const auto& g : grants) {
    if (g.identity == id) return g;
  }
  throw std::out_of_range(id);
}

// Commands and measurements of station i go in its partition, and only pair i may publish
// there (so a pair's peers can trust the station a measurement names).
TEST(SecurityDocuments, OnlyPairIMayCommandStationI) {
  const auto grants = RunGrants({2, 9});
  ASSERT_EQ(grants.size(), 7u);
  const Grant& sa2 = Find(grants, "sa-2");
  ASSERT_EQ(sa2.publish_in.size(), 2u);
  EXPECT_EQ(sa2.publish_in[0].first, "dofc/command");
  EXPECT_EQ(sa2.publish_in[0].second, "*/station-2");
  EXPECT_EQ(sa2.publish_in[1].first, "dofc/measurement");
  EXPECT_EQ(sa2.publish_in[1].second, "*/station-2");
  for (const auto& g : grants) {
    for (const auto& t : g.publish) EXPECT_NE(t, "dofc/command") << g.identity;
    for (const auto& t : g.publish) EXPECT_NE(t, "dofc/measurement") << g.identity;
    const bool plant = g.identity == "plant";
    for (const char* t : {"dofc/sensor", "dofc/plant_state"}) {
      EXPECT_EQ(std::count(g.publish.begin(), g.publish.end(), t), plant ? 1 : 0) << g.identity;
    }
    const bool coordinator = g.identity == "coordinator";
    EXPECT_EQ(std::count(g.publish.begin(), g.publish.end(), "dofc/gain"), coordinator ? 1 : 0);
  }
  EXPECT_TRUE(Find(grants, "observer").publish.empty());
  const std::string xml = PermissionsXml(sa2, 0, 230, "2026-01-01T00:00:00", "2027-01-01T00:00:00");
  EXPECT_THAT(xml, HasSubstr("<subject_name>CN=sa-2,O=dofc</subject_name>"));
  EXPECT_THAT(xml, HasSubstr("<topic>dofc/command</topic>\n          </topics>\n          "
                             "<partitions><partition>*/station-2</partition>"));
  EXPECT_THAT(xml, HasSubstr("<topic>dofc/measurement</topic>\n          </topics>\n          "
                             "<partitions><partition>*/station-2</partition>"));
  EXPECT_THAT(xml, HasSubstr("<min>0</min><max>230</max>"));
  EXPECT_THAT(xml, HasSubstr("<not_after>2027-01-01T00:00:00</not_after>"));
  EXPECT_THAT(xml, HasSubstr("<default>DENY</default>"));
  EXPECT_THAT(xml, Not(HasSubstr("station-9")));
}

TEST(SecurityDocuments, GovernanceEncryptsTheActuationPathAndSignsTheRest) {
  const std::string g = GovernanceXml(0, 230);
  EXPECT_THAT(g, HasSubstr("<allow_unauthenticated_participants>false<"));
  EXPECT_THAT(g, HasSubstr("<enable_join_access_control>true<"));
  for (const char* topic : {"dofc/command", "dofc/plant_state", "dofc/gain"}) {
    const auto at = g.find(std::string("<topic_expression>") + topic + "<");
    ASSERT_NE(at, std::string::npos) << topic;
    const std::string rule = g.substr(at, g.find("</topic_rule>", at) - at);
    EXPECT_THAT(rule, HasSubstr("<data_protection_kind>ENCRYPT<")) << topic;
    EXPECT_THAT(rule, HasSubstr("<metadata_protection_kind>ENCRYPT<")) << topic;
  }
  // The catch-all comes last (first match wins) and signs.
  const auto rest = g.find("<topic_expression>dofc/*<");
  ASSERT_NE(rest, std::string::npos);
  EXPECT_GT(rest, g.find("<topic_expression>dofc/gain<"));
  EXPECT_THAT(g.substr(rest), HasSubstr("<metadata_protection_kind>SIGN<"));
}

}  // namespace
}  // namespace dofc::nodes
