// The server end to end: real WebSocket clients on loopback against an in-process server.
//
// Waits are bounded by generous timeouts on conditions (a message arriving, a frame index
// passing), never by sleeping.

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>

#include "frame_codec.hpp"
#include "test_server_support.hpp"
#include "stalled_client.hpp"
#include "ws_client.hpp"

namespace drape {
namespace {

using nlohmann::json;
using std::chrono::milliseconds;
using test::TestServer;
using net::WsClient;

constexpr milliseconds kWait{10000};

// A 16 x 16 vertical cloth hanging from its top edge: light to simulate, quick to stream. Its
// self-collision is off: these tests are about the server, whose frame rate they count, also
// in the sanitized build.
json hanging_scene(int n = 16) {
  return {{"name", "test"},
          {"sleep", false},
          {"cloths", json::array({{{"nx", n}, {"ny", n}, {"pins", "top_edge"}, {"self_collision", false}}})}};
}

double mean_axis(const protocol::DecodedFrame& f, int axis) {
  double sum = 0;
  for (std::size_t k = 0; k < f.header.vertex_count; ++k) sum += f.positions[3 * k + static_cast<std::size_t>(axis)];
  return sum / f.header.vertex_count;
}

test::TestServerOptions with_limits(int max_clients, long max_particles) {
  test::TestServerOptions o;
  o.max_clients = max_clients;
  o.max_particles = max_particles;
  return o;
}

class Server : public ::testing::Test {
 protected:
  void start(const json& scene = hanging_scene(), test::TestServerOptions options = {}) {
    if (options.scene_dir.empty()) options.scene_dir = DRAPE_PROTOCOL_DIR "/scenes";
    m_server = std::make_unique<TestServer>(scene, options);
  }
  // A client that is open and has had its hello.
  std::unique_ptr<WsClient> connect(const std::string& subprotocol = "drape.1") {
    auto c = std::make_unique<WsClient>(m_endpoint, "127.0.0.1", m_server->port(), subprotocol);
    EXPECT_TRUE(c->wait_open(kWait));
    EXPECT_TRUE(c->wait_json("hello", kWait));
    return c;
  }
  // Sends a command and returns its reply, which must be ok.
  json ok(WsClient& c, json command) {
    const std::optional<json> reply = c.request(std::move(command), kWait);
    EXPECT_TRUE(reply.has_value());
    if (!reply) return json::object();
    EXPECT_TRUE(reply->value("ok", false)) << reply->dump();
    return *reply;
  }
  // Sends a command and checks that it is refused with that code.
  json refused(WsClient& c, json command, const std::string& code) {
    const std::optional<json> reply = c.request(std::move(command), kWait);
    EXPECT_TRUE(reply.has_value());
    if (!reply) return json::object();
    EXPECT_FALSE(reply->value("ok", true)) << reply->dump();
    EXPECT_EQ(reply->value("code", ""), code) << reply->dump();
    EXPECT_FALSE(reply->value("message", "").empty());
    return *reply;
  }
  // The first frame whose index is at least `frame`.
  protocol::DecodedFrame frame_at_least(WsClient& c, std::uint32_t frame) {
    const auto f = c.wait_frame(kWait, [frame](const protocol::DecodedFrame& d) { return d.header.frame >= frame; });
    EXPECT_TRUE(f.has_value()) << "no frame >= " << frame;
    return f ? *f : protocol::DecodedFrame{};
  }
  // Proof the simulation still runs: frames keep coming, newer than any seen so far.
  void expect_alive(WsClient& c) {
    const auto stats = c.wait_json("stats", kWait);
    ASSERT_TRUE(stats);
    frame_at_least(c, (*stats)["frame"].get<std::uint32_t>() + 2);
  }

  net::ClientEndpoint m_endpoint;
  std::unique_ptr<TestServer> m_server;
};

TEST_F(Server, ANewClientGetsHelloStateTopologyAndFrames) {
  start();
  WsClient c(m_endpoint, "127.0.0.1", m_server->port());
  ASSERT_TRUE(c.wait_open(kWait));
  const auto hello = c.wait_json("hello", kWait);
  ASSERT_TRUE(hello);
  EXPECT_EQ((*hello)["protocol"], "drape.1");
  EXPECT_EQ((*hello)["version"], 1);
  EXPECT_EQ((*hello)["rate"], 60.0);
  const auto state = c.wait_json("state", kWait);
  ASSERT_TRUE(state);
  ASSERT_EQ((*state)["cloths"].size(), 1u);
  EXPECT_EQ((*state)["cloths"][0]["nx"], 16);
  const auto topology = c.wait_json("topology", kWait);
  ASSERT_TRUE(topology);
  EXPECT_EQ((*topology)["triangles"].size(), 15u * 15u * 6u);
  const auto first = c.wait_frame(kWait);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->header.vertex_count, 256u);
  EXPECT_EQ(first->header.encoding, protocol::Encoding::f32);
  const auto later = frame_at_least(c, first->header.frame + 30);
  EXPECT_GT(later.header.time, first->header.time);
  EXPECT_NEAR(later.header.time - first->header.time, (later.header.frame - first->header.frame) / 60.0, 1e-9);
}

TEST_F(Server, AVersionMismatchClosesWithAReason) {
  start();
  WsClient wrong(m_endpoint, "127.0.0.1", m_server->port(), "drape.9");
  const auto closed = wrong.wait_closed(kWait);
  ASSERT_TRUE(closed);
  EXPECT_EQ(closed->code, net::kCloseVersionMismatch);
  EXPECT_NE(closed->reason.find("drape.1"), std::string::npos) << closed->reason;
  WsClient none(m_endpoint, "127.0.0.1", m_server->port(), "");
  const auto closed_none = none.wait_closed(kWait);
  ASSERT_TRUE(closed_none);
  EXPECT_EQ(closed_none->code, net::kCloseVersionMismatch);
  EXPECT_NE(closed_none->reason.find("no protocol version"), std::string::npos) << closed_none->reason;
  auto good = connect();
  expect_alive(*good);
}

TEST_F(Server, WindMovesTheClothDownwindInTheFrames) {
  start();
  auto c = connect();
  const json reply = ok(
      *c, {{"type", "set_params"}, {"wind", {{"model", "viscous"}, {"velocity", {0, 0, 4}}, {"coefficient", 0.002}}}});
  const std::uint32_t applied = reply["frame"];
  const protocol::DecodedFrame at = frame_at_least(*c, applied);
  const protocol::DecodedFrame later = frame_at_least(*c, applied + 60);
  EXPECT_GT(mean_axis(later, 2), mean_axis(at, 2) + 0.05);
}

TEST_F(Server, EveryChangeIsBroadcastToEveryViewer) {
  start();
  auto a = connect();
  auto b = connect();
  ok(*a, {{"type", "set_params"}, {"damping", 0.25}});
  const auto state = b->wait_json("state", kWait, [](const json& s) { return s["cloths"][0]["damping"] == 0.25; });
  EXPECT_TRUE(state) << "the other viewer should see the change";
}

TEST_F(Server, PauseStepAndResumeControlTheClock) {
  start();
  auto c = connect();
  const std::uint32_t paused_at = ok(*c, {{"type", "pause"}})["frame"];
  const protocol::DecodedFrame still = frame_at_least(*c, paused_at);
  // Two stats periods later the clock has not moved.
  c->wait_json("stats", kWait);
  const auto stats = c->wait_json("stats", kWait);
  ASSERT_TRUE(stats);
  EXPECT_EQ((*stats)["frame"], paused_at);
  EXPECT_EQ((*stats)["time"], still.header.time);
  EXPECT_TRUE((*stats)["paused"]);

  const json step = ok(*c, {{"type", "step"}, {"frames", 5}});
  const protocol::DecodedFrame last = frame_at_least(*c, step["last_frame"]);
  EXPECT_NEAR(last.header.time - still.header.time, 5 / 60.0, 1e-9);
  const auto after = c->wait_json("state", kWait, [&](const json& s) { return s["steps_left"] == 0 && s["paused"]; });
  EXPECT_TRUE(after);
  ok(*c, {{"type", "resume"}});
  frame_at_least(*c, step["last_frame"].get<std::uint32_t>() + 10);
}

TEST_F(Server, ResetWithANewGridSendsTheTopologyBeforeItsFrames) {
  start();
  auto c = connect();
  c->wait_json("topology", kWait);
  ok(*c, {{"type", "reset"}, {"cloth", 0}, {"nx", 10}, {"ny", 7}});
  // Messages keep their order: the new topology arrives before any frame of 70 vertices.
  bool topology_seen = false;
  for (;;) {
    const auto m = c->wait_for([](const net::Received&) { return true; }, kWait);
    ASSERT_TRUE(m);
    if (!m->binary) {
      topology_seen = topology_seen || json::parse(m->data).value("type", "") == "topology";
      continue;
    }
    const auto f = protocol::decode_frame(m->data.data(), m->data.size());
    ASSERT_TRUE(f);
    if (f->header.vertex_count == 70u) break;
    EXPECT_EQ(f->header.vertex_count, 256u);
  }
  EXPECT_TRUE(topology_seen);
}

TEST_F(Server, GrabDragsAParticleTowardsItsTarget) {
  start(hanging_scene());
  auto c = connect();
  const std::uint32_t at =
      ok(*c, {{"type", "grab"}, {"cloth", 0}, {"i", 0}, {"j", 0}, {"target", {-0.5, -0.2, 0.6}}})["frame"];
  const protocol::DecodedFrame later = frame_at_least(*c, at + 60);
  const double dx = later.positions[0] + 0.5, dy = later.positions[1] + 0.2, dz = later.positions[2] - 0.6;
  EXPECT_LT(std::sqrt(dx * dx + dy * dy + dz * dz), 0.05);
  ok(*c, {{"type", "release"}, {"cloth", 0}, {"particle", 0}});
}

TEST_F(Server, ObstaclesAndIntegratorChangesAppearInTheState) {
  start();
  auto c = connect();
  const json add = ok(*c, {{"type", "add_obstacle"}, {"shape", "sphere"}, {"center", {0, 0.5, 0.2}}, {"radius", 0.1}});
  const int id = add["obstacle"];
  ok(*c, {{"type", "update_obstacle"}, {"obstacle", id}, {"radius", 0.15}});
  ok(*c, {{"type", "set_integrator"}, {"method", "velocity_verlet"}, {"substeps", 8}});
  const auto state =
      c->wait_json("state", kWait, [](const json& s) { return s["integrator"]["method"] == "velocity_verlet"; });
  ASSERT_TRUE(state);
  EXPECT_EQ((*state)["integrator"]["substeps"], 8);
  EXPECT_EQ((*state)["obstacles"][0]["radius"], 0.15);
  const auto stats = c->wait_json("stats", kWait, [](const json& s) { return s["cloths"][0]["substeps"] == 8; });
  EXPECT_TRUE(stats);
  ok(*c, {{"type", "remove_obstacle"}, {"obstacle", id}});
  refused(*c, {{"type", "remove_obstacle"}, {"obstacle", id}}, "unknown_obstacle");
}

// With auto_dt an implicit method's step is error-controlled: at a tight tolerance the first steps
// of a frame are rejected (and taken again as halves), and stats count them.
TEST_F(Server, StatsCountTheStepsTheErrorControlRejects) {
  start();
  auto c = connect();
  ok(*c, {{"type", "set_integrator"}, {"method", "bdf2"}, {"dt", 1.0 / 60.0}, {"tolerance", 1e-8}});
  const auto stats = c->wait_json("stats", kWait, [](const json& s) { return s["rejected_steps"] > 0; });
  ASSERT_TRUE(stats) << "no rejected step";
  EXPECT_EQ((*stats)["cloths"][0]["substeps"] > 1, true) << "the controller proposes steps under a frame";
}

TEST_F(Server, SubscribeChoosesRateAndEncoding) {
  start();
  auto c = connect();
  const json reply = ok(*c, {{"type", "subscribe"}, {"rate", 10}, {"encoding", "q16"}});
  EXPECT_EQ(reply["rate"], 10.0);
  EXPECT_EQ(ok(*c, {{"type", "subscribe"}, {"rate", 1000}})["rate"], 60.0) << "capped at the server's rate";
  const protocol::DecodedFrame first = c->wait_frame(kWait, [&](const protocol::DecodedFrame& f) {
                                          return f.header.encoding == protocol::Encoding::q16;
                                        }).value_or(protocol::DecodedFrame{});
  ASSERT_EQ(first.header.vertex_count, 256u);
  // q16 positions stay within the frame's bounds and near the cloth's plane.
  for (std::size_t k = 0; k < first.header.vertex_count; ++k) EXPECT_LE(std::abs(first.positions[3 * k + 2]), 0.1);
  ok(*c, {{"type", "subscribe"}, {"frames", false}});
  const auto stats = c->wait_json("stats", kWait);
  ASSERT_TRUE(stats);
  c->take_all();
  c->wait_json("stats", kWait);
  c->wait_json("stats", kWait);
  for (const net::Received& m : c->take_all()) EXPECT_FALSE(m.binary) << "no frames after frames: false";
}

// Paced: it counts the server's frames against the wall clock, so it holds only while the world
// keeps its schedule (an optimised build with the CPU to itself; scripts/test-all.sh runs it
// alone). A world slower than real time is also sent frames by wall time (PROTOCOL.md 6.2).
TEST_F(Server, PacedSubscriberAtTenFramesASecondSeesEverySixthFrame) {
  start();
  auto c = connect();
  ok(*c, {{"type", "subscribe"}, {"rate", 10}, {"encoding", "q16"}});
  // At 10 of the server's 60 frames/s the client sees every sixth frame (counted from the first
  // frame of the new subscription: the new encoding tells it from frames sent before).
  const auto is_q16 = [](const protocol::DecodedFrame& f) { return f.header.encoding == protocol::Encoding::q16; };
  std::vector<std::uint32_t> indices{c->wait_frame(kWait, is_q16).value().header.frame};
  while (indices.size() < 8) indices.push_back(c->wait_frame(kWait).value().header.frame);
  for (std::size_t k = 1; k < indices.size(); ++k)
    EXPECT_EQ(indices[k] - indices[k - 1], 6u) << "frames " << ::testing::PrintToString(indices);
}

TEST_F(Server, ASlowSubscriberStillSeesChangesMadeWhilePaused) {
  start();
  auto c = connect();
  ok(*c, {{"type", "subscribe"}, {"rate", 2}});
  ok(*c, {{"type", "pause"}});
  const std::uint32_t at = ok(*c, {{"type", "reset"}, {"cloth", 0}, {"nx", 4}, {"ny", 4}})["frame"];
  const auto frame = c->wait_frame(kWait, [](const protocol::DecodedFrame& f) { return f.header.vertex_count == 16; });
  ASSERT_TRUE(frame) << "the change made while paused must reach a 2 frames/s client";
  EXPECT_GE(frame->header.frame, at);
}

TEST_F(Server, ALateJoinerGetsFramesThatMatchItsTopology) {
  start();
  auto q16 = connect();
  ok(*q16, {{"type", "subscribe"}, {"encoding", "q16"}});
  ok(*q16, {{"type", "reset"}, {"cloth", 0}, {"nx", 5}, {"ny", 3}});
  frame_at_least(*q16, 0);
  auto late = connect();
  const auto topology = late->wait_json("topology", kWait);
  ASSERT_TRUE(topology);
  EXPECT_EQ((*topology)["nx"], 5);
  const auto first = late->wait_frame(kWait);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->header.vertex_count, 15u);
  EXPECT_EQ(first->header.encoding, protocol::Encoding::f32);
}

TEST_F(Server, SnapshotRestoreAndScenes) {
  start();
  auto c = connect();
  // Paused, the world's time stands still from the pause's frame on: the snapshot holds that time.
  const json pause = ok(*c, {{"type", "pause"}});
  ok(*c, {{"type", "snapshot"}, {"name", "start"}});
  const double t0 = frame_at_least(*c, pause["frame"]).header.time;
  const json step = ok(*c, {{"type", "step"}, {"frames", 10}});
  EXPECT_GT(frame_at_least(*c, step["last_frame"]).header.time, t0);
  const json restore = ok(*c, {{"type", "restore"}, {"name", "start"}});
  EXPECT_EQ(frame_at_least(*c, restore["frame"]).header.time, t0);
  refused(*c, {{"type", "restore"}, {"name", "never"}}, "unknown_snapshot");

  ok(*c, {{"type", "load_scene"}, {"name", "materials"}});
  const auto state = c->wait_json("state", kWait, [](const json& s) { return s["cloths"].size() == 4; });
  ASSERT_TRUE(state);
  EXPECT_EQ((*state)["scene"], "materials");
  const json got = ok(*c, {{"type", "get_state"}});
  EXPECT_EQ(got["state"]["cloths"].size(), 4u);
  refused(*c, {{"type", "load_scene"}, {"name", "../scenes/nail"}}, "unknown_scene");
}

// The stats report per cloth its contacts and the time its contact passes took: the fold scene's
// cloth folds onto itself within its first second.
TEST_F(Server, StatsReportEachClothsContactsAndTheirTime) {
  start();
  auto c = connect();
  ok(*c, {{"type", "load_scene"}, {"name", "fold"}});
  const auto stats = c->wait_json("stats", milliseconds(60000), [](const json& s) {
    return s["cloths"].size() == 1 && s["cloths"][0]["contact"]["contacts"].get<long>() > 0;
  });
  ASSERT_TRUE(stats) << "no contact within a minute";
  const json& contact = (*stats)["cloths"][0]["contact"];
  EXPECT_GE(contact["candidates"].get<long>(), contact["contacts"].get<long>());
  EXPECT_EQ(contact["failures"], 0);
  EXPECT_GT(contact["ms"].get<double>(), 0.0);
}

TEST_F(Server, BadInputGetsAnErrorAndChangesNothing) {
  start(hanging_scene(), with_limits(64, 100000));
  auto c = connect();
  auto observer = connect();
  auto raw_error = [&](const std::string& text, const std::string& code) {
    c->send_text(text);
    const auto reply = c->wait_json("reply", kWait, [](const json& r) { return r["id"].is_null(); });
    ASSERT_TRUE(reply) << text.substr(0, 80);
    EXPECT_EQ((*reply)["code"], code) << text.substr(0, 80);
  };
  raw_error("{\"type\": \"pause\"", "bad_json");
  raw_error("{\"type\": \"set_params\", \"damping\": NaN}", "bad_json");
  raw_error("{\"type\": \"set_params\", \"damping\": 1e400}", "out_of_range");
  raw_error(std::string(100000, '['), "too_deep");
  raw_error("[1, 2]", "bad_message");
  refused(*c, {{"type", "explode"}}, "unknown_type");
  refused(*c, {{"type", "set_material"}}, "missing_field");
  refused(*c, {{"type", "set_params"}, {"damping", "lots"}}, "wrong_type");
  refused(*c, {{"type", "set_params"}, {"structural", {{"stiffness", 0}}}}, "out_of_range");
  refused(*c, {{"type", "set_params"}, {"structural", {{"stiffness", -10}}}}, "out_of_range");
  refused(*c, {{"type", "set_params"}, {"particle_mass", -1}}, "out_of_range");
  refused(*c, {{"type", "set_params"}, {"stiffness", 5}}, "unknown_field");
  refused(*c, {{"type", "reset"}, {"nx", 4096}, {"ny", 4096}}, "too_many_particles");
  refused(*c, {{"type", "set_params"}, {"cloth", 3}, {"damping", 0.1}}, "unknown_cloth");
  refused(*c, {{"type", "update_obstacle"}, {"obstacle", 3}, {"radius", 0.1}}, "unknown_obstacle");
  c->send_binary(std::string("\x01\x02\x03", 3));
  const auto binary = c->wait_json("reply", kWait, [](const json& r) { return r["code"] == "binary_not_accepted"; });
  EXPECT_TRUE(binary);
  // Nothing changed: the cloth is as it was, and the simulation runs on for everyone.
  const json state = ok(*c, {{"type", "get_state"}})["state"];
  EXPECT_EQ(state["cloths"][0]["nx"], 16);
  EXPECT_EQ(state["cloths"][0]["damping"], 0.0);
  EXPECT_EQ(state["cloths"][0]["fabric"]["stretch_u"], fabric_preset("canvas")->stretch_u);
  expect_alive(*observer);
  expect_alive(*c);
}

TEST_F(Server, OversizedMessagesCloseThatConnectionOnly) {
  start();
  auto big = connect();
  auto other = connect();
  big->send_text("{\"type\": \"get_state\", \"pad\": \"" + std::string(2 << 20, 'x') + "\"}");
  const auto closed = big->wait_closed(kWait);
  ASSERT_TRUE(closed);
  EXPECT_EQ(closed->code, 1009);  // message too big
  expect_alive(*other);
}

TEST_F(Server, ClientsBeyondTheLimitAreClosedWithAReason) {
  start(hanging_scene(), with_limits(2, 1L << 20));
  auto a = connect();
  auto b = connect();
  WsClient third(m_endpoint, "127.0.0.1", m_server->port());
  const auto closed = third.wait_closed(kWait);
  ASSERT_TRUE(closed);
  EXPECT_EQ(closed->code, 1013);
  EXPECT_NE(closed->reason.find("at most 2 clients"), std::string::npos) << closed->reason;
  expect_alive(*a);
}

TEST_F(Server, HttpServesFilesHealthAndRefusesTraversal) {
  const std::filesystem::path web =
      std::filesystem::temp_directory_path() / ("drape_web_" + std::to_string(::getpid()));
  std::filesystem::create_directories(web);
  std::ofstream(web / "index.html") << "<html>viewer</html>";
  test::TestServerOptions options;
  options.web_dir = web.string();
  start(hanging_scene(), options);
  test::HttpResult r = test::http_get(m_server->port(), "/");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.body, "<html>viewer</html>");
  r = test::http_get(m_server->port(), "/health");
  ASSERT_EQ(r.status, 200);
  const json health = json::parse(r.body);
  for (const char* field : {"uptime", "frame", "fps", "clients", "particles", "diverged"})
    EXPECT_TRUE(health.contains(field)) << field;
  EXPECT_EQ(health["particles"], 256);
  for (const char* target : {"/../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/..%2f..%2fetc/passwd", "//etc/passwd",
                             "/%2E%2E%5C%2E%2E%5Cetc%5Cpasswd"}) {
    r = test::http_get(m_server->port(), target);
    EXPECT_EQ(r.status, 400) << target;
    EXPECT_EQ(r.body.find("root:"), std::string::npos) << target;
  }
  EXPECT_EQ(test::http_get(m_server->port(), "/index.sh").status, 403);
  EXPECT_EQ(test::http_get(m_server->port(), "/missing.html").status, 404);
  EXPECT_EQ(test::http_get(m_server->port(), "/", "POST").status, 405);
  std::filesystem::remove_all(web);
}

TEST_F(Server, PacedTwentyClientsKeepTheirRateWhileOneIsStalled) {
  // What is measured is the network's fan-out, so the 64 x 64 cloth is cheap to step whatever the
  // machine: heavy particles under weak gravity, symplectic Euler with steps of up to a frame
  // (three steps a frame, as in drape bench stream), so that the simulation leaves the frame's
  // time to the sending. A canvas cloth at the default mass takes 19 ms a frame on a 2 GHz core.
  json scene = hanging_scene(64);
  scene["cloths"][0]["particle_mass"] = 0.2;
  scene["cloths"][0]["gravity"] = {0, -0.2, 0};
  scene["integrator"] = {{"method", "symplectic_euler"}, {"dt", 1.0 / 60.0}};
  start(scene);
  test::StalledClient stalled("127.0.0.1", m_server->port());
  ASSERT_TRUE(stalled.handshake_ok());
  std::vector<std::unique_ptr<WsClient>> clients;
  for (int k = 0; k < 19; ++k) {
    clients.push_back(connect());
    clients.back()->set_keep_frames(false);
  }
  // Measure over 120 frames (2 s of simulation) once everyone is connected.
  auto& probe = *clients.front();
  const auto start_stats = probe.wait_json("stats", kWait, [](const json& s) { return s["clients"] == 20; });
  ASSERT_TRUE(start_stats);
  std::vector<std::uint64_t> before;
  for (auto& c : clients) before.push_back(c->frames_received());
  const std::uint32_t from = (*start_stats)["frame"];
  const auto end_stats = probe.wait_json("stats", milliseconds(20000),
                                         [&](const json& s) { return s["frame"].get<std::uint32_t>() >= from + 120; });
  ASSERT_TRUE(end_stats);
  const std::uint32_t frames = (*end_stats)["frame"].get<std::uint32_t>() - from;
  for (std::size_t k = 0; k < clients.size(); ++k)
    EXPECT_GE(static_cast<double>(clients[k]->frames_received() - before[k]), 0.9 * frames) << "client " << k;
  // The simulation kept its rate, the stalled client is flagged and its queue stayed bounded.
  EXPECT_GE((*end_stats)["fps"].get<double>(), 54.0);
  EXPECT_EQ((*end_stats)["lagging_clients"], 1);
  const std::size_t frame_bytes = protocol::frame_bytes(protocol::Encoding::f32, 64 * 64);
  EXPECT_LE((*end_stats)["send_buffered_bytes"].get<std::size_t>(), 20 * (2 * frame_bytes + (256u << 10)) + (1u << 20));
}

TEST_F(Server, AnOverloadedServerCountsOverrunsAndReportsRealTimeHonestly) {
  // 128 x 128 at 1000 frames/s: each frame needs more than its 1 ms.
  json scene = hanging_scene(128);
  test::TestServerOptions options;
  options.rate = 1000;
  start(scene, options);
  auto c = connect();
  c->set_keep_frames(false);
  c->wait_json("stats", kWait);
  const auto stats = c->wait_json("stats", kWait);
  ASSERT_TRUE(stats);
  EXPECT_GT((*stats)["overruns"].get<int>(), 0);
  EXPECT_LT((*stats)["realtime_factor"].get<double>(), 0.9);
  EXPECT_LT((*stats)["fps"].get<double>(), 900.0);
  // Simulated time is frames / rate: no frame is silently stretched.
  EXPECT_NEAR((*stats)["time"].get<double>(), (*stats)["frame"].get<double>() / 1000.0, 1e-9);
}

// The real executable: SIGTERM closes every client with 1001 and exits 0.
TEST(ServeProcess, SigtermClosesClientsAndExitsCleanly) {
  int out[2];
  ASSERT_EQ(::pipe(out), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::dup2(out[1], 1);
    ::close(out[0]);
    ::execl(DRAPE_BINARY, DRAPE_BINARY, "serve", "--port", "0", "--no-web", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(out[1]);
  // The first line names the port: "drape serve: http://127.0.0.1:PORT/ ...".
  std::string line;
  for (char ch; line.find('\n') == std::string::npos && ::read(out[0], &ch, 1) == 1;) line += ch;
  const std::size_t colon = line.find("127.0.0.1:");
  ASSERT_NE(colon, std::string::npos) << line;
  const int port = std::stoi(line.substr(colon + 10));
  net::ClientEndpoint endpoint;
  WsClient c(endpoint, "127.0.0.1", static_cast<std::uint16_t>(port));
  ASSERT_TRUE(c.wait_open(kWait));
  ASSERT_TRUE(c.wait_frame(kWait));
  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  const auto closed = c.wait_closed(kWait);
  ASSERT_TRUE(closed);
  EXPECT_EQ(closed->code, 1001);
  EXPECT_EQ(closed->reason, "server shutting down");
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  ::close(out[0]);
}

}  // namespace
}  // namespace drape
