#pragma once
// `drape serve` (also `drape` with no subcommand): the simulation server, and
// `drape protocol-docs`, which regenerates the protocol's schemas and field reference.

#include <string>

namespace CLI {
class App;
}

namespace drape {

struct ServeOptions {
  std::string bind = "127.0.0.1";
  int port = 8080;
  double rate = 60.0;  // frames per second
  std::string scene;   // scene file; empty: the built-in default scene
  int max_clients = 64;
  long max_particles = 1L << 20;
  std::string web_dir = DRAPE_WEB_DIR;
  bool no_web = false;
  std::string scene_dir = DRAPE_SCENE_DIR;
  int threads = 1;     // simulation threads
  std::string record;  // run log to write (run_log.hpp); empty: none
};

CLI::App* add_serve_command(CLI::App& app, ServeOptions& options);
int serve(const ServeOptions& options);

// The built-in scene: a 32 x 32 canvas cloth hanging from its top corners over a sphere.
const char* default_scene_json();

struct ProtocolDocsOptions {
  std::string protocol_dir = DRAPE_SCENE_DIR "/..";
  bool check = false;  // compare instead of writing; exit 1 on a difference
};
void add_protocol_docs_command(CLI::App& app, ProtocolDocsOptions& options);

}  // namespace drape
