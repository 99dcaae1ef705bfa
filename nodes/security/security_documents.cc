#include "security/security_documents.hpp"

#include <fmt/format.h>

#include "transport/node_names.hpp"
#include "transport/topic_names.hpp"

namespace dofc::nodes {
namespace {

std::string Header(const char* xsd) {
  return fmt::format(
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
      "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/{}\">\n",
      xsd);
}

std::string Domains(int lo, int hi, const char* indent) {
  return fmt::format(
      "{0}<domains>\n{0}  <id_range><min>{1}</min><max>{2}</max></id_range>\n"
      "{0}</domains>\n",
      indent, lo, hi);
}

std::string TopicRule(const std::string& expression, const char* metadata, const char* data) {
  return fmt::format(
      "        <topic_rule>\n"
      "          <topic_expression>{}</topic_expression>\n"
      "          <enable_discovery_protection>true</enable_discovery_protection>\n"
      "          <enable_liveliness_protection>true</enable_liveliness_protection>\n"
      "          <enable_read_access_control>true</enable_read_access_control>\n"
      "          <enable_write_access_control>true</enable_write_access_control>\n"
      "          <metadata_protection_kind>{}</metadata_protection_kind>\n"
      "          <data_protection_kind>{}</data_protection_kind>\n"
      "        </topic_rule>\n",
      expression, metadata, data);
}

std::string Topics(const std::vector<std::string>& topics) {
  std::string s = "          <topics>\n";
  for (const auto& t : topics) s += fmt::format("            <topic>{}</topic>\n", t);
  return s + "          </topics>\n";
}

}  // namespace

std::vector<Grant> RunGrants(const std::vector<int>& stations) {
  namespace t = transport;  // the node and topic names
  const std::vector<std::string> all(std::begin(t::kAllTopics), std::end(t::kAllTopics));
  std::vector<Grant> g;
  g.push_back({t::kPlantNode,
               {t::kSensorTopic, t::kPlantStateTopic, t::kStatusTopic},
               {t::kCommandTopic, t::kStatusTopic},
               {}});
  g.push_back({t::kCoordinatorNode, {t::kGainTopic, t::kStatusTopic}, {t::kStatusTopic}, {}});
  g.push_back({t::kRecorderNode, {t::kStatusTopic}, all, {}});
  g.push_back({t::kObserverIdentity, {}, all, {}});
  g.push_back({t::kLauncherNode, {}, {t::kStatusTopic}, {}});
  for (int s : stations) {
    g.push_back({t::PairNodeName(s),
                 {t::kStatusTopic},
                 {t::kSensorTopic, t::kMeasurementTopic, t::kGainTopic, t::kStatusTopic},
                 {{t::kCommandTopic, fmt::format("*/station-{}", s)},
                  {t::kMeasurementTopic, fmt::format("*/station-{}", s)}}});
  }
  return g;
}

std::string SubjectName(const std::string& identity) {
  return fmt::format("CN={},O=dofc", identity);
}

std::string GovernanceXml(int domain_min, int domain_max) {
  std::string x = Header("omg_shared_ca_governance.xsd");
  x += "  <domain_access_rules>\n    <domain_rule>\n";
  x += Domains(domain_min, domain_max, "      ");
  x += "      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n"
       "      <enable_join_access_control>true</enable_join_access_control>\n"
       "      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>\n"
       "      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>\n"
       "      <rtps_protection_kind>NONE</rtps_protection_kind>\n"
       "      <topic_access_rules>\n";
  // First match wins: the actuation path (commands, and the plant state that carries the
  // applied forces) and the gains encrypted, the rest signed.
  x += TopicRule(transport::kCommandTopic, "ENCRYPT", "ENCRYPT");
  x += TopicRule(transport::kPlantStateTopic, "ENCRYPT", "ENCRYPT");
  x += TopicRule(transport::kGainTopic, "ENCRYPT", "ENCRYPT");
  x += TopicRule(fmt::format("{}*", transport::kTopicPrefix), "SIGN", "NONE");
  x += "      </topic_access_rules>\n    </domain_rule>\n  </domain_access_rules>\n</dds>\n";
  return x;
}

std::string PermissionsXml(const Grant& grant, int domain_min, int domain_max,
                           const std::string& not_before, const std::string& not_after) {
  std::string x = Header("omg_shared_ca_permissions.xsd");
  x += "  <permissions>\n";
  x += fmt::format("    <grant name=\"{}\">\n", grant.identity);
  x += fmt::format("      <subject_name>{}</subject_name>\n", SubjectName(grant.identity));
  x += fmt::format(
      "      <validity><not_before>{}</not_before><not_after>{}</not_after>"
      "</validity>\n",
      not_before, not_after);
  x += "      <allow_rule>\n";
  x += Domains(domain_min, domain_max, "        ");
  auto rule = [&](const char* kind, const std::vector<std::string>& topics,
                  const std::string& partition) {
    if (topics.empty()) return;
    x += fmt::format("        <{}>\n", kind);
    x += Topics(topics);
    x += fmt::format("          <partitions><partition>{}</partition></partitions>\n", partition);
    x += fmt::format("        </{}>\n", kind);
  };
  rule("publish", grant.publish, "*");
  for (const auto& [topic, partition] : grant.publish_in) rule("publish", {topic}, partition);
  rule("subscribe", grant.subscribe, "*");
  x += "      </allow_rule>\n      <default>DENY</default>\n    </grant>\n  "
       "</permissions>\n</dds>\n";
  return x;
}

}  // namespace dofc::nodes
