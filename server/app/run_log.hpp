#pragma once
// Run logs: what `drape serve --record LOG` writes so that `drape run --replay LOG` can
// reproduce the served run's frames bit for bit.
//
// A served world changes only by commands applied between frames, and each frame either
// advances the clock by 1 / rate s or (paused, after a change or for a joiner's refresh) gets a
// new index without advancing. Given the starting scene, every command with the index of the
// frame after which it was applied, and which frames advanced, the deterministic core gives the
// same states again (for any thread count). The log is JSON Lines:
//
//   {"drape_log": 1, "rate": 60, "max_particles": N, "name": "...", "scene": {...}}   first line
//   {"after": F, "command": {...}}           a command applied between frames F and F + 1
//   {"after": F, "load_scene": {...}, "name": "..."}   a load_scene, with the scene it loaded
//   {"frame": F, "advanced": true, "hash": "0123456789abcdef"}   frame F was published
//
// The hash covers the simulation time and every cloth's positions (bit patterns of the
// doubles), so a replay checks itself frame by frame.

#include <cstdint>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drape/core/simulation.hpp"

namespace drape {

constexpr int kRunLogVersion = 1;

// 64-bit hash of the simulation time and of every cloth's id, size and positions, in id order.
std::uint64_t frame_hash(const Simulation& sim);
std::string hash_text(std::uint64_t hash);  // 16 lowercase hex digits

class RunRecorder {
 public:
  // Opens (truncates) the log; throws std::runtime_error if it cannot. A later write that fails
  // (a full disk) is reported once on stderr and ends the recording, never the server.
  explicit RunRecorder(const std::string& path);

  void begin(double rate, long max_particles, const std::string& scene_name, const nlohmann::json& scene);
  void command(std::uint32_t after, const nlohmann::json& body);
  void load_scene(std::uint32_t after, const std::string& scene_name, const nlohmann::json& scene);
  void frame(std::uint32_t index, bool advanced, const Simulation& sim);
  void flush() {
    if (!m_failed) m_out.flush();
  }

 private:
  void write(const nlohmann::json& line);
  std::ofstream m_out;
  std::string m_path;
  int m_unflushed_frames = 0;
  bool m_failed = false;
};

// A log read back: the header, then the entries in order.
struct RunLog {
  double rate = 60.0;
  long max_particles = 0;
  std::string scene_name;
  nlohmann::json scene;
  struct Entry {
    enum class Kind { command, load_scene, frame } kind = Kind::frame;
    std::uint32_t index = 0;  // `after` for commands and scene loads, `frame` for frames
    nlohmann::json body;      // the command, or the scene
    std::string scene_name;   // load_scene only
    bool advanced = false;    // frames only
    std::string hash;         // frames only
    long line = 0;            // 1-based line of the log, for messages
  };
  std::vector<Entry> entries;
};

// Reads a log; on failure returns nullopt and sets `error` (with the line number).
std::optional<RunLog> read_run_log(const std::string& path, std::string& error);

}  // namespace drape
