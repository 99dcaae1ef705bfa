#pragma once

#include <dds/dds.h>

#include <string>

namespace dofc::transport {

/// The DDS Security (OMG DDS-Security 1.1, builtin plugins) material of one participant: PEM
/// files for the identity CA, this participant's identity certificate and private key, the
/// permissions CA, and the S/MIME-signed governance and permissions documents. All paths are
/// absolute file paths (not URIs). Empty identity_certificate: security off.
struct SecurityFiles {
  std::string identity_ca;           ///< PEM, the CA that issued every identity certificate.
  std::string identity_certificate;  ///< PEM, X.509 certificate of this participant.
  std::string private_key;           ///< PEM, its private key (unencrypted).
  std::string permissions_ca;        ///< PEM, the CA that signed governance and permissions.
  std::string governance;            ///< governance.p7s (signed XML).
  std::string permissions;           ///< permissions.p7s of this participant (signed XML).

  bool enabled() const { return !identity_certificate.empty(); }
};

/// The files `dofc security init DIR` wrote for `identity` (e.g. "plant", "sa-2"):
/// DIR/ca/{identity_ca,permissions_ca}.pem, DIR/governance.p7s and
/// DIR/identities/<identity>/{cert,key}.pem, permissions.p7s.
/// @throws std::invalid_argument naming the missing file and what to do
///   ("run 'dofc security init DIR' with this node among its identities").
SecurityFiles SecurityFilesFor(const std::string& dir, const std::string& identity);

/// Adds the dds.sec.* properties that make Cyclone load the builtin authentication
/// (PKI-DH), access-control and cryptographic plugins with `files` to a participant QoS.
/// The plugins are taken from SecurityPluginDir(). Precondition: files.enabled().
void AddSecurityProperties(dds_qos_t* qos, const SecurityFiles& files);

/// Where the Cyclone security plugin libraries (libdds_security_auth.so, …) are: the
/// environment variable DOFC_DDS_SECURITY_DIR if set, else the directory of the loaded libddsc
/// or its "libddsc0debian" subdirectory (Debian's layout), whichever has them; "" if neither
/// (Cyclone then searches the dynamic linker's path).
std::string SecurityPluginDir();

}  // namespace dofc::transport
