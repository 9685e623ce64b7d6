#pragma once
// The two interfaces between the network side and the simulation side of the server.
//
// Each side calls the other only through these, from its own thread, and neither call may
// block: the simulation hands over finished messages and the network queues them for the
// Asio loop; the network hands over checked commands and the simulation queues them for the
// next frame boundary.

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "message_check.hpp"

namespace drape::net {

using ClientId = std::uint64_t;
using ClothId = int;

// The binary frames of one published frame, encoded once and shared by every client. Only the
// cloths that moved are present; the encodings nobody asked for are empty.
struct FrameSet {
  std::uint32_t frame = 0;
  std::vector<std::pair<ClothId, std::string>> f32;
  std::vector<std::pair<ClothId, std::string>> q16;
};

// A change of the world's description: the new state message, the topology messages of cloths
// that are new or were rebuilt with another grid size, and the cloths that are gone.
struct WorldUpdate {
  std::string state;
  std::vector<std::pair<ClothId, std::string>> topologies;
  std::vector<ClothId> removed;
};

// Implemented by the network side; called from the simulation thread.
class ServerOutput {
 public:
  virtual ~ServerOutput() = default;
  virtual void reply(ClientId client, std::string text) = 0;
  virtual void broadcast(std::string text) = 0;  // stats and events, to every client
  virtual void world_changed(WorldUpdate update) = 0;
  virtual void frames(std::shared_ptr<FrameSet> frames) = 0;
};

// Who is listening, as the network side last saw it.
struct Audience {
  int clients = 0;
  int lagging = 0;
  std::size_t buffered_bytes = 0;  // queued in every client's send buffer, as of the last frame
  bool wants_f32 = false;
  bool wants_q16 = false;
};

// Implemented by the simulation side; called from the network thread.
class CommandSink {
 public:
  virtual ~CommandSink() = default;
  // Queues a command for the next frame boundary; false if the client has too many queued.
  virtual bool submit(ClientId client, protocol::Command command) = 0;
  // The audience changed. `refresh`: some client needs every cloth's current frame (it just
  // joined or changed encoding), so the next frame set carries all cloths.
  virtual void set_audience(const Audience& audience, bool refresh) = 0;
  // The body of GET /health.
  virtual std::string health_json() = 0;
};

}  // namespace drape::net
