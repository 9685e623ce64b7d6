#include "run_log.hpp"

#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace drape {
namespace {

using nlohmann::json;

// One 64-bit word into the hash: xor, multiply by an odd constant, fold the high half down.
std::uint64_t mix(std::uint64_t h, std::uint64_t word) {
  h ^= word;
  h *= 0x9E3779B97F4A7C15ull;
  return h ^ (h >> 32);
}

std::uint64_t bits_of(double x) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &x, sizeof bits);
  return bits;
}

}  // namespace

std::uint64_t frame_hash(const Simulation& sim) {
  std::uint64_t h = mix(0xCBF29CE484222325ull, bits_of(sim.time()));
  for (ClothId id : sim.cloth_ids()) {
    const Field3& x = sim.positions(id);
    h = mix(mix(h, static_cast<std::uint64_t>(id)), static_cast<std::uint64_t>(x.rows()));
    for (Eigen::Index k = 0; k < x.rows(); ++k)
      for (Eigen::Index a = 0; a < 3; ++a) h = mix(h, bits_of(x(k, a)));
  }
  return h;
}

std::string hash_text(std::uint64_t hash) {
  char text[17];
  std::snprintf(text, sizeof text, "%016" PRIx64, hash);
  return text;
}

RunRecorder::RunRecorder(const std::string& path) : m_out(path, std::ios::binary | std::ios::trunc), m_path(path) {
  if (!m_out) throw std::runtime_error("cannot write the run log " + path);
}

void RunRecorder::write(const json& line) {
  if (m_failed) return;
  m_out << line.dump() << '\n';
  if (!m_out) {  // a full disk must not stop the server: say so once and stop recording
    m_failed = true;
    std::fprintf(stderr, "drape: writing the run log %s failed; recording stopped\n", m_path.c_str());
  }
}

void RunRecorder::begin(double rate, long max_particles, const std::string& scene_name, const json& scene) {
  write({{"drape_log", kRunLogVersion},
         {"rate", rate},
         {"max_particles", max_particles},
         {"name", scene_name},
         {"scene", scene}});
  flush();
}

void RunRecorder::command(std::uint32_t after, const json& body) {
  json command = body;
  command.erase("id");  // the client's, not the world's
  write({{"after", after}, {"command", std::move(command)}});
  flush();
}

void RunRecorder::load_scene(std::uint32_t after, const std::string& scene_name, const json& scene) {
  write({{"after", after}, {"load_scene", scene}, {"name", scene_name}});
  flush();
}

void RunRecorder::frame(std::uint32_t index, bool advanced, const Simulation& sim) {
  write({{"frame", index}, {"advanced", advanced}, {"hash", hash_text(frame_hash(sim))}});
  if (++m_unflushed_frames >= 60) {  // about once a second: a killed server loses little
    m_unflushed_frames = 0;
    flush();
  }
}

std::optional<RunLog> read_run_log(const std::string& path, std::string& error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = "cannot read " + path;
    return std::nullopt;
  }
  RunLog log;
  std::string text;
  long line = 0;
  auto fail = [&](const std::string& why) {
    error = path + ":" + std::to_string(line) + ": " + why;
    return std::nullopt;
  };
  while (std::getline(in, text)) {
    ++line;
    if (text.empty()) continue;
    const json j = json::parse(text, nullptr, false);
    if (!j.is_object()) return fail("not a JSON object");
    try {
      if (line == 1) {
        if (j.value("drape_log", 0) != kRunLogVersion) return fail("not a version 1 Drape run log");
        log.rate = j.at("rate").get<double>();
        log.max_particles = j.at("max_particles").get<long>();
        log.scene_name = j.at("name").get<std::string>();
        log.scene = j.at("scene");
        continue;
      }
      RunLog::Entry e;
      e.line = line;
      if (j.contains("frame")) {
        e.kind = RunLog::Entry::Kind::frame;
        e.index = j.at("frame").get<std::uint32_t>();
        e.advanced = j.at("advanced").get<bool>();
        e.hash = j.at("hash").get<std::string>();
      } else if (j.contains("command")) {
        e.kind = RunLog::Entry::Kind::command;
        e.index = j.at("after").get<std::uint32_t>();
        e.body = j.at("command");
      } else if (j.contains("load_scene")) {
        e.kind = RunLog::Entry::Kind::load_scene;
        e.index = j.at("after").get<std::uint32_t>();
        e.body = j.at("load_scene");
        e.scene_name = j.at("name").get<std::string>();
      } else {
        return fail("neither a frame, a command nor a scene load");
      }
      log.entries.push_back(std::move(e));
    } catch (const json::exception& e) {
      return fail(std::string("malformed entry: ") + e.what());
    }
  }
  if (line == 0) return fail("empty log");
  return log;
}

}  // namespace drape
