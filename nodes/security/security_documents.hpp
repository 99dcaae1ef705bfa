#pragma once

#include <string>
#include <vector>

namespace dofc::nodes {

/// What one identity of a dofc run may do (a <grant> of the DDS-Security permissions document).
struct Grant {
  std::string identity;                ///< "plant", "sa-2", … (the certificate's CN).
  std::vector<std::string> publish;    ///< Topics it may publish, in any partition of the run.
  std::vector<std::string> subscribe;  ///< Topics it may subscribe to.
  /// Topics it may publish only in these partitions (DDS patterns), e.g. dofc/command in
  /// "*/station-2".
  std::vector<std::pair<std::string, std::string>> publish_in;
};

/// The identities of a run with pairs at `stations` and what each may do:
/// - plant: publishes dofc/sensor, dofc/plant_state; subscribes dofc/command;
/// - sa-<i>: publishes dofc/measurement and dofc/command only in "*/station-<i>";
///   subscribes dofc/sensor, dofc/measurement, dofc/gain;
/// - coordinator: publishes dofc/gain;
/// - recorder and observer: subscribe to every dofc topic (observer: a read-only tool);
/// - launcher: subscribes dofc/status.
/// Everyone publishes and subscribes dofc/status except the launcher and observer (subscribe only).
/// Precondition: stations >= 1, distinct.
std::vector<Grant> RunGrants(const std::vector<int>& stations);

/// The certificate subject of an identity: "CN=<identity>,O=dofc" (permissions syntax); the
/// certificate itself is issued for "/O=dofc/CN=<identity>".
std::string SubjectName(const std::string& identity);

/// The governance document (DDS-Security 1.1 XML, unsigned) for domains [domain_min,
/// domain_max]: unauthenticated participants refused, join access control on, discovery and
/// liveliness encrypted; dofc/command, dofc/plant_state (it carries the applied forces) and
/// dofc/gain data and submessages encrypted; the other dofc topics' (sensor, measurement,
/// status) submessages signed (origin authentication), data in clear; read and write access
/// control on every topic.
std::string GovernanceXml(int domain_min, int domain_max);

/// The permissions document (unsigned) with one <grant> per entry of `grants`, valid from
/// `not_before` to `not_after` (ISO 8601 UTC, e.g. "2026-12-13T00:00:00"), default DENY.
std::string PermissionsXml(const Grant& grant, int domain_min, int domain_max,
                           const std::string& not_before, const std::string& not_after);

}  // namespace dofc::nodes
