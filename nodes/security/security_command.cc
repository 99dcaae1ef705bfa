#include "security/security_command.hpp"

#include <memory>

#include "security/security_init.hpp"

namespace dofc::nodes {

void AddSecurityCommands(CLI::App& app, std::function<int()>& run) {
  CLI::App* sec = app.add_subcommand(
      "security", "DDS Security material: CA, identities, governance and permissions");
  sec->require_subcommand(1);
  auto o = std::make_shared<SecurityInitOptions>();
  CLI::App* init = sec->add_subcommand(
      "init", "Create a CA, one identity per node and signed governance/permissions in DIR");
  init->add_option("dir", o->dir, "Output directory (new or empty)")->required();
  init->add_option("--stations", o->stations, "Stations of the S/A pairs, e.g. 2,9")
      ->required()
      ->delimiter(',');
  init->add_option("--domain-min", o->domain_min, "Lowest DDS domain id covered (default 0)");
  init->add_option("--domain-max", o->domain_max,
                   "Highest DDS domain id covered (default 230, the most Cyclone accepts)");
  init->add_option("--days", o->days, "Validity of certificates and permissions (default 365)");
  init->add_flag("--force", o->force, "Replace the files of a non-empty DIR");
  init->callback([&run, o] {
    run = [o] {
      RunSecurityInit(*o);
      return 0;
    };
  });
}

}  // namespace dofc::nodes
