#include "security/security_init.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

#include "model/input_error.hpp"
#include "security/security_documents.hpp"

namespace dofc::nodes {
namespace {

namespace fs = std::filesystem;

// Runs openssl with `args`; throws with its stderr on failure.
void OpenSsl(const std::string& openssl, const std::vector<std::string>& args,
             const fs::path& err_file) {
  std::vector<std::string> argv = {openssl};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> c;
  for (auto& a : argv) c.push_back(a.data());
  c.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("dofc security init: fork failed");
  if (pid == 0) {
    const int fd = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (fd >= 0) {
      ::dup2(fd, STDERR_FILENO);
      ::dup2(fd, STDOUT_FILENO);
    }
    ::execvp(c[0], c.data());
    ::_exit(127);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::ifstream in(err_file);
    std::stringstream ss;
    ss << in.rdbuf();
    std::string err = ss.str();
    while (!err.empty() && (err.back() == '\n' || err.back() == '\r')) err.pop_back();
    throw std::runtime_error(fmt::format(
        "dofc security init: '{} {}' failed (exit {}){}{}", openssl, fmt::join(args, " "),
        WIFEXITED(status) ? WEXITSTATUS(status) : -1, err.empty() ? "" : ": ",
        WIFEXITED(status) && WEXITSTATUS(status) == 127 && err.empty()
            ? "openssl not found; install Debian's openssl package"
            : err));
  }
}

std::string IsoUtc(std::chrono::system_clock::time_point t) {
  const std::time_t tt = std::chrono::system_clock::to_time_t(t);
  std::tm tm{};
  gmtime_r(&tt, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

void WriteText(const fs::path& p, const std::string& text) {
  std::ofstream out(p);
  out << text;
  if (!out) throw std::runtime_error("dofc security init: cannot write " + p.string());
}

}  // namespace

void RunSecurityInit(const SecurityInitOptions& o) {
  if (o.dir.empty()) throw model::InputError("dofc security init: DIR is required");
  if (o.stations.empty()) {
    throw model::InputError(
        "dofc security init: --stations is empty; give the pairs' stations, e.g. --stations 2,9");
  }
  std::set<int> seen;
  for (int s : o.stations) {
    if (s < 1) {
      throw model::InputError(
          fmt::format("dofc security init --stations: station {} is not a 1-based DOF index", s));
    }
    if (!seen.insert(s).second) {
      throw model::InputError(
          fmt::format("dofc security init --stations: station {} is given twice", s));
    }
  }
  if (o.domain_min < 0 || o.domain_max > 230 || o.domain_min > o.domain_max) {
    throw model::InputError(
        fmt::format("dofc security init --domains: got {}-{}, expected 0 <= min <= max <= 230 (the "
                    "highest id Cyclone's access control accepts)",
                    o.domain_min, o.domain_max));
  }
  if (o.days < 1) {
    throw model::InputError(
        fmt::format("dofc security init --days: got {}, expected >= 1", o.days));
  }
  const fs::path dir(o.dir);
  if (fs::exists(dir) && !fs::is_directory(dir)) {
    throw model::InputError(
        fmt::format("dofc security init {}: exists and is not a directory", o.dir));
  }
  if (fs::exists(dir) && !fs::is_empty(dir) && !o.force) {
    throw model::InputError(fmt::format(
        "dofc security init {}: the directory is not empty (existing keys would be replaced); "
        "choose a new directory or pass --force",
        o.dir));
  }
  fs::create_directories(dir / "ca");
  fs::create_directories(dir / "identities");
  ::chmod((dir / "ca").c_str(), 0700);
  const fs::path err = dir / ".openssl.log";
  const std::string days = std::to_string(o.days);
  auto ca = [&](const std::string& stem, const std::string& cn) {
    OpenSsl(o.openssl,
            {"req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
             "-sha256", "-days", days, "-subj", "/O=dofc/CN=" + cn, "-keyout",
             (dir / "ca" / (stem + "_key.pem")).string(), "-out",
             (dir / "ca" / (stem + ".pem")).string()},
            err);
    ::chmod((dir / "ca" / (stem + "_key.pem")).c_str(), 0600);
  };
  ca("identity_ca", "dofc identity CA");
  ca("permissions_ca", "dofc permissions CA");
  auto sign = [&](const fs::path& xml, const fs::path& p7s) {
    OpenSsl(o.openssl,
            {"smime", "-sign", "-text", "-in", xml.string(), "-out", p7s.string(), "-signer",
             (dir / "ca" / "permissions_ca.pem").string(), "-inkey",
             (dir / "ca" / "permissions_ca_key.pem").string()},
            err);
  };
  WriteText(dir / "governance.xml", GovernanceXml(o.domain_min, o.domain_max));
  sign(dir / "governance.xml", dir / "governance.p7s");
  const auto now = std::chrono::system_clock::now();
  const std::string not_before = IsoUtc(now - std::chrono::hours(24));
  const std::string not_after = IsoUtc(now + std::chrono::hours(24) * o.days);
  nlohmann::json ids = nlohmann::json::array();
  int serial = 1;
  for (const Grant& g : RunGrants(o.stations)) {
    const fs::path id = dir / "identities" / g.identity;
    fs::create_directories(id);
    OpenSsl(o.openssl,
            {"req", "-new", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
             "-sha256", "-subj", "/O=dofc/CN=" + g.identity, "-keyout", (id / "key.pem").string(),
             "-out", (id / "cert.csr").string()},
            err);
    ::chmod((id / "key.pem").c_str(), 0600);
    OpenSsl(
        o.openssl,
        {"x509", "-req", "-sha256", "-days", days, "-set_serial", std::to_string(++serial), "-in",
         (id / "cert.csr").string(), "-CA", (dir / "ca" / "identity_ca.pem").string(), "-CAkey",
         (dir / "ca" / "identity_ca_key.pem").string(), "-out", (id / "cert.pem").string()},
        err);
    fs::remove(id / "cert.csr");
    WriteText(id / "permissions.xml",
              PermissionsXml(g, o.domain_min, o.domain_max, not_before, not_after));
    sign(id / "permissions.xml", id / "permissions.p7s");
    ids.push_back({{"identity", g.identity},
                   {"subject", SubjectName(g.identity)},
                   {"publish", g.publish},
                   {"publish_in", g.publish_in},
                   {"subscribe", g.subscribe}});
  }
  fs::remove(err);
  const nlohmann::json manifest = {{"stations", o.stations},
                                   {"domains", {o.domain_min, o.domain_max}},
                                   {"not_before", not_before},
                                   {"not_after", not_after},
                                   {"identities", ids}};
  WriteText(dir / "manifest.json", manifest.dump(2) + "\n");
  std::cout << fmt::format(
      "dofc security init: {} identities (plant, coordinator, recorder, observer, launcher, "
      "sa-{}) in {}; valid until {} UTC; keep {}/ca/*_key.pem offline\n",
      ids.size(), fmt::join(o.stations, ", sa-"), o.dir, not_after, o.dir);
}

}  // namespace dofc::nodes
