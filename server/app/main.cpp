// drape: the command-line entry point. With no subcommand it serves, as `drape serve` does.

#include <CLI/CLI.hpp>

#include "run_command.hpp"
#include "serve_command.hpp"

int main(int argc, char** argv) {
  CLI::App app{"Drape: a cloth simulation of particles joined by springs"};
  app.require_subcommand(0, 1);
  drape::RunOptions run;
  drape::add_run_command(app, run);
  drape::ServeOptions serve;
  drape::add_serve_command(app, serve);
  drape::ProtocolDocsOptions docs;
  drape::add_protocol_docs_command(app, docs);
  CLI11_PARSE(app, argc, argv);
  if (app.get_subcommands().empty()) return drape::serve(serve);
  return 0;
}
