#pragma once
// Turning a client's text message into a validated command, or into an error with a code.
//
// The check runs in three passes, each rejecting before the next costs anything: the nesting
// depth is measured on the raw text (so a 100,000-deep array never reaches the parser), the
// text is parsed, and the object is checked field by field against protocol_schema.hpp. A
// command that passes has only known fields, of the right kinds, within their ranges; what
// depends on the world (ids, merged parameters) is checked when it is applied.

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "protocol_schema.hpp"

namespace drape::protocol {

// Error codes of replies (PROTOCOL.md, "Errors").
namespace code {
inline constexpr const char* bad_json = "bad_json";
inline constexpr const char* too_deep = "too_deep";
inline constexpr const char* bad_message = "bad_message";
inline constexpr const char* unknown_type = "unknown_type";
inline constexpr const char* unknown_field = "unknown_field";
inline constexpr const char* missing_field = "missing_field";
inline constexpr const char* wrong_type = "wrong_type";
inline constexpr const char* out_of_range = "out_of_range";
inline constexpr const char* invalid_argument = "invalid_argument";
inline constexpr const char* unknown_cloth = "unknown_cloth";
inline constexpr const char* unknown_obstacle = "unknown_obstacle";
inline constexpr const char* unknown_snapshot = "unknown_snapshot";
inline constexpr const char* unknown_scene = "unknown_scene";
inline constexpr const char* too_many_particles = "too_many_particles";
inline constexpr const char* busy = "busy";
inline constexpr const char* binary_not_accepted = "binary_not_accepted";
inline constexpr const char* internal = "internal";
}  // namespace code

struct ProtocolError {
  std::string code;     // one of code::
  std::string message;  // readable, starts with the field's path when there is one
  std::string field;    // path of the offending field ("wind.velocity[1]"), empty if none
};

// A message that passed every check.
struct Command {
  const ObjectDef* def = nullptr;  // def->name is the type
  nlohmann::json id;               // the client's id (integer or string), null if none
  nlohmann::json body;             // the whole message object
  const std::string& type() const { return def->name; }
};

struct CheckResult {
  std::optional<Command> command;  // set when the message is valid
  ProtocolError error;             // otherwise
  nlohmann::json id;               // the message's id if one could be read, else null
  std::string type;                // the message's type if one could be read
};

// Deepest nesting of arrays and objects in a JSON text (strings are skipped), stopping early
// once it passes `limit`.
int nesting_depth(std::string_view text, int limit);

CheckResult check_message(std::string_view text);

// Checks a parsed value against an object description; path prefixes field names in errors.
std::optional<ProtocolError> check_object(const nlohmann::json& value, const ObjectDef& def,
                                          const std::string& path = "");

// Parses and checks a scene document (a file's text, or load_scene's inline scene).
std::optional<ProtocolError> check_scene_text(std::string_view text, nlohmann::json& scene);

}  // namespace drape::protocol
