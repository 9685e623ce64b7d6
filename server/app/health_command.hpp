#pragma once
// `drape health`: asks a running `drape serve` for GET /health and exits 0 only if it answers
// 200 with "status": "ok" within the timeout (the container's HEALTHCHECK).

#include <string>

namespace CLI {
class App;
}

namespace drape {

struct HealthOptions {
  std::string host = "127.0.0.1";
  int port = 8080;
  double timeout = 3.0;  // s, for the whole request
  bool quiet = false;    // print nothing, only the exit status
};

void add_health_command(CLI::App& app, HealthOptions& options);

// 0: healthy; 1: no answer, an HTTP error or a status other than "ok" (with a message on stderr).
int check_health(const HealthOptions& options);

}  // namespace drape
