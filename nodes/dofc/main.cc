// dofc: direct output feedback control of flexible structures, one binary with subcommands.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <exception>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include "design/design_command.hpp"
#include "model/input_error.hpp"
#include "plot/plot_command.hpp"
#include "recorder/recorder_commands.hpp"
#include "security/security_command.hpp"
#include "testbed/testbed_commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "dofc: direct output feedback control (DOFC) of large flexible structures, after C. L. "
      "Chen (Caltech, 1982)"};
  app.require_subcommand(1);
  app.footer(
      "Exit status (every subcommand):\n"
      "  0    ok: done, certified stable, the run's energy decayed\n"
      "  1    other error (a computation or a node failed; the message says which)\n"
      "  2    bad input (one line on stderr: which file or flag, what is wrong, what to do)\n"
      "  3    not certified: the continuous (Theorem 2.1) or the sampled loop at the rate is\n"
      "       unstable; the testbed starts nothing (--allow-unstable flies it anyway)\n"
      "  4    the plant interlock tripped or the plant diverged (report.json verdict)\n"
      "  130  interrupted by SIGINT, 143 by SIGTERM (report.json written with what is known)\n"
      "Mode shapes (design output, scenario initial { modal_displacement modal_velocity }):\n"
      "  mass-normalised (Phi^T M Phi = I), ascending omega, each shape's largest |entry|\n"
      "  positive (the first such DOF on a tie). Physical initial conditions (added to\n"
      "  the modal ones):\n"
      "  initial { displacement { dof: 10 value: 0.01 } velocity { dof: 3 value: -0.1 }\n"
      "            static_load { dof: 10 force: 5 } }  [m], [m/s], [N]; DOFs 1-based.\n"
      "Units: SI (m, kg, s, N, J); frequencies rad/s; damping as ratios; modal\n"
      "  coordinates m*sqrt(kg).");
  std::function<int()> run;
  dofc::nodes::AddDesignCommands(app, run);
  dofc::nodes::AddTestbedCommands(app, run);
  dofc::recorder::AddRecorderCommands(app, run);
  dofc::nodes::AddPlotCommand(app, run);
  dofc::nodes::AddSecurityCommands(app, run);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help prints the usage and succeeds.
    // Usage errors follow the same contract as every other bad input: one line on stderr.
    std::string usage = "dofc";
    for (const CLI::App* a = &app; !a->get_subcommands().empty();) {
      a = a->get_subcommands().front();
      usage += " " + a->get_name();
    }
    std::string message = e.what();
    // "A subcommand is required" alone hides a mistyped subcommand or flag: name what was left.
    const std::vector<std::string> left = app.remaining(/*recurse=*/true);
    if (!left.empty() && message.find(left.front()) == std::string::npos) {
      message += " (not understood:";
      for (const std::string& arg : left) message += " " + arg;
      message += ")";
    }
    std::replace(message.begin(), message.end(), '\n', ' ');
    std::cerr << "dofc: error: " << message << "; see '" << usage << " --help'\n";
    return dofc::nodes::kExitBadInput;
  }
  try {
    return run ? run() : dofc::nodes::kExitBadInput;
  } catch (const dofc::model::InputError& e) {
    std::cerr << "dofc: error: " << e.what() << '\n';
    return dofc::nodes::kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "dofc: failed: " << e.what() << '\n';
    return dofc::nodes::kExitFailure;
  }
}
