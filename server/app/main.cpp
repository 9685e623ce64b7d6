// drape: the command-line entry point. With no subcommand it serves, as `drape serve` does.

#include <CLI/CLI.hpp>

#include "bench/bench_command.hpp"
#include "health_command.hpp"
#include "run_command.hpp"
#include "serve_command.hpp"

int main(int argc, char** argv) {
  CLI::App app{"Drape: a cloth simulation of particles joined by springs"};
  app.require_subcommand(1, 1);
  drape::RunOptions run;
  drape::add_run_command(app, run);
  drape::ServeOptions serve;
  drape::add_serve_command(app, serve);
  drape::ProtocolDocsOptions docs;
  drape::add_protocol_docs_command(app, docs);
  drape::BenchCommandOptions bench;
  drape::add_bench_command(app, bench);
  drape::HealthOptions health;
  drape::add_health_command(app, health);
  try {
    if (argc == 1)
      app.parse(std::string("serve"));  // so that serve's environment variables apply too
    else
      app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return 0;
}
