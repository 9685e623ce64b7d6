#pragma once
// `drape run`: simulate a scene as fast as possible, without network, print progress and a
// summary, and optionally write the frames (the protocol's binary format) or a final OBJ.

#include <string>

namespace CLI {
class App;
}

namespace drape {

struct RunOptions {
  std::string scene;     // scene file; empty: one size x size cloth hanging from its top corners
  double seconds = 2.0;  // s of simulated time
  int size = 32;         // particles per side of the default cloth
  std::string material = "canvas";
  std::string method;     // integrator name; empty: the scene's (rk4 by default)
  double dt = 0.0;        // s, largest step; 0: the scene's
  bool fixed_dt = false;  // use dt as is, not capped by the stable-step estimate
  double rate = 60.0;     // frames per simulated second
  int threads = 1;        // worker threads, including the main one
  std::string out;        // .obj: the final shape; any other name: every frame, binary
  std::string encoding = "f32";
  bool quiet = false;  // no progress lines
  bool json = false;   // the summary as one JSON object on stdout
  std::string replay;  // run log of `drape serve --record` to reproduce; empty: simulate the scene
};

// Adds the `run` subcommand to app; its callback runs the simulation and prints to stdout.
void add_run_command(CLI::App& app, RunOptions& options);

// Runs the simulation; returns the process exit code (2 if a cloth diverged).
int run_simulation(const RunOptions& options);

// Reproduces a recorded run; returns 0 if every frame matches the log's hashes, 3 at the first
// that does not (or if the log does not fit the world), 1 if the log cannot be read.
int replay_run(const RunOptions& options);

}  // namespace drape
