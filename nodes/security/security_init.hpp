#pragma once

#include <string>
#include <vector>

namespace dofc::nodes {

/// `dofc security init DIR`: the DDS Security material of a dofc deployment.
struct SecurityInitOptions {
  std::string dir;            ///< Output directory; must not exist or be empty (unless force).
  std::vector<int> stations;  ///< Pair stations to issue identities for (sa-<i>).
  int domain_min = 0;         ///< Domains the governance and permissions cover.
  int domain_max = 230;       // Cyclone's access control parses domain ids 0..230 only
  int days = 365;             ///< Validity of certificates and permissions [days].
  bool force = false;         ///< Overwrite an existing DIR's files.
  std::string openssl = "openssl";  ///< The openssl command (PATH lookup).
};

/// Creates, with the openssl command:
/// - DIR/ca/identity_ca.pem (+ _key.pem): the CA that issues identity certificates;
/// - DIR/ca/permissions_ca.pem (+ _key.pem): the CA that signs governance and permissions;
/// - DIR/governance.xml and its S/MIME-signed DIR/governance.p7s (GovernanceXml);
/// - for every identity of RunGrants(stations): DIR/identities/<id>/{cert,key}.pem (EC P-256,
///   subject /O=dofc/CN=<id>), permissions.xml and permissions.p7s;
/// - DIR/manifest.json: identities, stations, domains, validity.
/// Keys are written 0600, DIR/ca/*_key.pem stay with the operator (nodes need only their own
/// identity directory plus ca/*.pem and governance.p7s).
/// @throws model::InputError for bad options or a non-empty DIR without force;
///   std::runtime_error naming the openssl call and its stderr if it fails.
void RunSecurityInit(const SecurityInitOptions& options);

}  // namespace dofc::nodes
