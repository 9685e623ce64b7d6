// The message checks against the committed fixtures, and the generated schemas and reference
// against the committed files.

#include <gtest/gtest.h>

#include "json_schema.hpp"
#include "message_check.hpp"
#include "protocol_test_support.hpp"

namespace drape {
namespace {

using nlohmann::json;
using test::protocol_path;
using test::read_file;
using test::read_json;

// The text of an invalid fixture: raw text, a repeated prefix, or a message to serialise.
std::string fixture_text(const json& fixture) {
  if (fixture.contains("text")) return fixture["text"].get<std::string>();
  if (fixture.contains("repeat")) {
    const json& r = fixture["repeat"];
    std::string text;
    for (int k = 0; k < r["count"].get<int>(); ++k) text += r["prefix"].get<std::string>();
    for (int k = 0; k < r["count"].get<int>() && r.contains("suffix"); ++k) text += r["suffix"].get<std::string>();
    return text;
  }
  return fixture["message"].dump();
}

TEST(ProtocolMessages, EveryValidFixtureIsAccepted) {
  const json fixtures = read_json("fixtures/messages/valid.json");
  ASSERT_GE(fixtures.size(), protocol::client_messages().size());
  std::set<std::string> types;
  for (const json& f : fixtures) {
    const protocol::CheckResult r = protocol::check_message(f["message"].dump());
    EXPECT_TRUE(r.command.has_value()) << f["name"] << ": " << r.error.message;
    if (r.command) {
      types.insert(r.command->type());
      EXPECT_EQ(r.command->id, f["message"].value("id", json()));
    }
  }
  for (const protocol::ObjectDef* def : protocol::client_messages())
    EXPECT_EQ(types.count(def->name), 1u) << "no valid fixture of " << def->name;
}

TEST(ProtocolMessages, EveryInvalidFixtureGetsItsCodeAndField) {
  const json fixtures = read_json("fixtures/messages/invalid.json");
  for (const json& f : fixtures) {
    const protocol::CheckResult r = protocol::check_message(fixture_text(f));
    EXPECT_FALSE(r.command.has_value()) << f["name"];
    EXPECT_EQ(r.error.code, f["code"].get<std::string>()) << f["name"] << ": " << r.error.message;
    EXPECT_EQ(r.error.field, f.value("field", std::string())) << f["name"];
    EXPECT_FALSE(r.error.message.empty());
  }
}

TEST(ProtocolMessages, ErrorsKeepTheIdAndTypeTheyCouldRead) {
  const protocol::CheckResult r = protocol::check_message(R"({"type": "set_params", "id": "abc", "damping": -1})");
  EXPECT_EQ(r.id, "abc");
  EXPECT_EQ(r.type, "set_params");
  EXPECT_EQ(r.error.message, "damping: must be in [0, 1000] (got -1)");
}

TEST(ProtocolMessages, NestingDepthIsMeasuredWithoutParsing) {
  EXPECT_EQ(protocol::nesting_depth(R"({"a": [1, {"b": "[[[[{{{"}]})", 100), 3);
  EXPECT_EQ(protocol::nesting_depth(R"("\"[[[")", 100), 0);
  // Stops early: a 10 MB run of brackets is not scanned to its end.
  EXPECT_EQ(protocol::nesting_depth(std::string(10'000'000, '['), 32), 33);
}

TEST(ProtocolDocs, SchemasMatchTheMessageTables) {
  std::vector<const protocol::ObjectDef*> docs(protocol::client_messages());
  docs.push_back(&protocol::scene_def());
  for (const protocol::ObjectDef* def : docs) {
    const std::string path = protocol_path("schemas/" + protocol::schema_file_name(*def));
    EXPECT_EQ(read_file(path), protocol::schema_of(*def).dump(2) + "\n")
        << path << " is out of date: run drape protocol-docs";
  }
}

TEST(ProtocolDocs, ReferenceInProtocolMdMatchesTheMessageTables) {
  const std::string text = read_file(protocol_path("PROTOCOL.md"));
  const std::string reference = protocol::field_reference_markdown();
  EXPECT_NE(text.find(reference), std::string::npos) << "PROTOCOL.md's field reference is out of date: run drape "
                                                        "protocol-docs";
}

TEST(ProtocolDocs, EveryErrorCodeIsDocumented) {
  const std::string text = read_file(protocol_path("PROTOCOL.md"));
  for (const char* code :
       {protocol::code::bad_json, protocol::code::too_deep, protocol::code::bad_message, protocol::code::unknown_type,
        protocol::code::unknown_field, protocol::code::missing_field, protocol::code::wrong_type,
        protocol::code::out_of_range, protocol::code::invalid_argument, protocol::code::unknown_cloth,
        protocol::code::unknown_obstacle, protocol::code::unknown_snapshot, protocol::code::unknown_scene,
        protocol::code::too_many_particles, protocol::code::busy, protocol::code::binary_not_accepted,
        protocol::code::internal})
    EXPECT_NE(text.find(std::string("`") + code + "`"), std::string::npos) << code << " is not in PROTOCOL.md";
}

}  // namespace
}  // namespace drape
