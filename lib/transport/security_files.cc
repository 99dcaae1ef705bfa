#include "transport/security_files.hpp"

#include <dlfcn.h>
#include <fmt/format.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>

namespace dofc::transport {
namespace {

namespace fs = std::filesystem;

std::string Require(const fs::path& file, const std::string& dir, const std::string& identity) {
  if (!fs::is_regular_file(file)) {
    throw std::invalid_argument(fmt::format(
        "security material {}: {} does not exist; run 'dofc security init {}' with '{}' among "
        "its identities (e.g. --stations covering this pair)",
        dir, file.string(), dir, identity));
  }
  return fs::absolute(file).string();
}

std::string Plugin(const std::string& dir, const char* name) {
  const std::string file = fmt::format("libdds_security_{}.so", name);
  return dir.empty() ? fmt::format("dds_security_{}", name) : (fs::path(dir) / file).string();
}

}  // namespace

SecurityFiles SecurityFilesFor(const std::string& dir, const std::string& identity) {
  const fs::path root(dir);
  if (!fs::is_directory(root)) {
    throw std::invalid_argument(fmt::format(
        "security material {}: not a directory; create it with 'dofc security init {}'", dir, dir));
  }
  const fs::path id = root / "identities" / identity;
  SecurityFiles f;
  f.identity_ca = Require(root / "ca" / "identity_ca.pem", dir, identity);
  f.permissions_ca = Require(root / "ca" / "permissions_ca.pem", dir, identity);
  f.governance = Require(root / "governance.p7s", dir, identity);
  f.identity_certificate = Require(id / "cert.pem", dir, identity);
  f.private_key = Require(id / "key.pem", dir, identity);
  f.permissions = Require(id / "permissions.p7s", dir, identity);
  return f;
}

std::string SecurityPluginDir() {
  if (const char* env = std::getenv("DOFC_DDS_SECURITY_DIR"); env != nullptr && *env != '\0') {
    return env;
  }
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&dds_create_participant), &info) != 0 &&
      info.dli_fname != nullptr) {
    const fs::path lib_dir = fs::path(info.dli_fname).parent_path();
    for (const fs::path& d : {lib_dir, lib_dir / "libddsc0debian"}) {
      if (fs::exists(d / "libdds_security_auth.so")) return d.string();
    }
  }
  return "";
}

void AddSecurityProperties(dds_qos_t* qos, const SecurityFiles& files) {
  const std::string dir = SecurityPluginDir();
  auto uri = [](const std::string& path) { return "file:" + path; };
  const std::pair<const char*, std::string> props[] = {
      {"dds.sec.auth.library.path", Plugin(dir, "auth")},
      {"dds.sec.auth.library.init", "init_authentication"},
      {"dds.sec.auth.library.finalize", "finalize_authentication"},
      {"dds.sec.crypto.library.path", Plugin(dir, "crypto")},
      {"dds.sec.crypto.library.init", "init_crypto"},
      {"dds.sec.crypto.library.finalize", "finalize_crypto"},
      {"dds.sec.access.library.path", Plugin(dir, "ac")},
      {"dds.sec.access.library.init", "init_access_control"},
      {"dds.sec.access.library.finalize", "finalize_access_control"},
      {"dds.sec.auth.identity_ca", uri(files.identity_ca)},
      {"dds.sec.auth.identity_certificate", uri(files.identity_certificate)},
      {"dds.sec.auth.private_key", uri(files.private_key)},
      {"dds.sec.access.permissions_ca", uri(files.permissions_ca)},
      {"dds.sec.access.governance", uri(files.governance)},
      {"dds.sec.access.permissions", uri(files.permissions)},
  };
  for (const auto& [name, value] : props) dds_qset_prop(qos, name, value.c_str());
}

}  // namespace dofc::transport
