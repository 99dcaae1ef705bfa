// dofc: direct output feedback control of flexible structures, one binary with subcommands.
#include <CLI/CLI.hpp>
#include <exception>
#include <functional>
#include <iostream>

#include "design/design_command.hpp"
#include "model/input_error.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "dofc: direct output feedback control (DOFC) of large flexible structures, after C. L. "
      "Chen (Caltech, 1982)"};
  app.require_subcommand(1);
  std::function<int()> run;
  dofc::nodes::AddDesignCommands(app, run);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : dofc::nodes::kExitBadInput;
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
