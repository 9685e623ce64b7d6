#pragma once
// `drape run`: simulate a scene as fast as possible, without network, and print a summary.

#include <string>

namespace CLI {
class App;
}

namespace drape {

struct RunOptions {
  double seconds = 2.0;        // s of simulated time
  int size = 32;               // particles per side of the default cloth
  std::string method = "rk4";  // integrator name
  double dt = 1.0 / 600.0;     // s, largest step
  bool fixed_dt = false;       // use dt as is, not capped by the stable-step estimate
  double rate = 60.0;          // frames per simulated second
  int threads = 1;             // worker threads, including the main one
  std::string material = "canvas";
};

// Adds the `run` subcommand to app; its callback runs the simulation and prints to stdout.
void add_run_command(CLI::App& app, RunOptions& options);

// Runs the simulation; returns the process exit code.
int run_simulation(const RunOptions& options);

}  // namespace drape
