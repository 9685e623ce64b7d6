// drape: the command-line entry point.

#include <CLI/CLI.hpp>

#include "run_command.hpp"

int main(int argc, char** argv) {
  CLI::App app{"Drape: a cloth simulation of particles joined by springs"};
  app.require_subcommand(1);
  drape::RunOptions run;
  drape::add_run_command(app, run);
  CLI11_PARSE(app, argc, argv);
  return 0;
}
