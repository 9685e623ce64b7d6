#pragma once
// Shared helpers of the protocol and server tests: fixture files and checked commands.

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "message_check.hpp"

namespace drape::test {

inline std::string protocol_path(const std::string& relative) {
  return std::string(DRAPE_PROTOCOL_DIR) + "/" + relative;
}

inline std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

inline nlohmann::json read_json(const std::string& relative) {
  return nlohmann::json::parse(read_file(protocol_path(relative)));
}

// A command from JSON that must pass the message checks.
inline protocol::Command command(const nlohmann::json& message) {
  protocol::CheckResult checked = protocol::check_message(message.dump());
  if (!checked.command) throw std::runtime_error("fixture command refused: " + checked.error.message);
  return *checked.command;
}

}  // namespace drape::test
