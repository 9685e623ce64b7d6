#pragma once
// A WebSocket client of `drape serve`, for `drape bench stream`, the tests and the benchmarks.
//
// One ClientEndpoint runs one background Asio thread that serves every WsClient made on it,
// so fifty clients need one thread, not fifty. A WsClient keeps what the server sends in
// arrival order until the test takes it; every wait is a condition-variable wait with a timeout.
// Every method may be called from any thread while the io thread receives.
//
// This header keeps websocketpp and Asio out of the files that use it.

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "frame_codec.hpp"

namespace drape::net {

using Clock = std::chrono::steady_clock;

// One message from the server.
struct Received {
  bool binary = false;
  std::string data;      // the payload: JSON text or a binary frame
  Clock::time_point at;  // when the io thread received it
};

// How a connection ended.
struct CloseInfo {
  int code = 0;  // the WebSocket close code the server sent; 1006 if there was no close frame or the handshake failed
  std::string reason;  // the server's close reason; for a failed handshake, why it failed
};

// Runs the io thread for its clients. It must outlive every WsClient made on it.
class ClientEndpoint {
 public:
  ClientEndpoint();   // starts the io thread
  ~ClientEndpoint();  // stops it (connections still open are dropped)
  ClientEndpoint(const ClientEndpoint&) = delete;
  ClientEndpoint& operator=(const ClientEndpoint&) = delete;

  struct Impl;

 private:
  friend class WsClient;
  std::unique_ptr<Impl> m_impl;
};

class WsClient {
 public:
  using FrameHook = std::function<void(const protocol::FrameHeader&, Clock::time_point)>;

  // Opens ws://host:port<resource>, offering `subprotocol` unless it is empty. Connecting goes on
  // in the background: see wait_open.
  WsClient(ClientEndpoint& endpoint, const std::string& host, std::uint16_t port,
               const std::string& subprotocol = "drape.1", const std::string& resource = "/ws");
  ~WsClient();  // closes cleanly (1000) if open, waiting up to 2 s for the server's answer
  WsClient(const WsClient&) = delete;
  WsClient& operator=(const WsClient&) = delete;

  // True once the WebSocket handshake has completed, even if the server has closed the
  // connection since (as it does at once on a protocol version mismatch); false on a timeout or
  // a failed handshake.
  bool wait_open(std::chrono::milliseconds timeout);

  // Messages sent before the connection is open are queued and sent when it opens; after it
  // closed they are dropped.
  void send_text(std::string text);
  void send_binary(std::string bytes);

  // Keeping binary frames (the default) can be turned off, as benchmarks do: then frames are
  // only counted and the newest frame's header kept (frames kept before stay). Text messages
  // are always kept.
  void set_keep_frames(bool keep);

  // Waits until a kept message satisfies pred; removes and returns it. Earlier messages that do
  // not match stay. Returns nothing on a timeout, or at once when the connection has closed and
  // no kept message matches. pred runs with the client's lock held: it must not call the client.
  std::optional<Received> wait_for(const std::function<bool(const Received&)>& pred, std::chrono::milliseconds timeout);
  // Waits for a JSON text message whose "type" is `type` and that satisfies pred (default: any);
  // removes it and returns it parsed.
  std::optional<nlohmann::json> wait_json(const std::string& type, std::chrono::milliseconds timeout,
                                          const std::function<bool(const nlohmann::json&)>& pred = nullptr);
  // Sends command with a fresh integer "id" (overwriting any; ids start at 1048576 so that they
  // do not collide with small ids a test picks) and waits for the reply with that id.
  std::optional<nlohmann::json> request(nlohmann::json command, std::chrono::milliseconds timeout);
  // Waits for a kept binary frame that decodes (protocol::decode_frame) and satisfies pred.
  std::optional<protocol::DecodedFrame> wait_frame(
      std::chrono::milliseconds timeout, const std::function<bool(const protocol::DecodedFrame&)>& pred = nullptr);
  // Removes and returns every kept message, in arrival order.
  std::vector<Received> take_all();

  // Waits until the connection has closed (or failed) and says how.
  std::optional<CloseInfo> wait_closed(std::chrono::milliseconds timeout);
  // Starts the closing handshake; a connection still connecting is dropped.
  void close(int code = 1000, const std::string& reason = "");
  bool is_open() const;

  // The HTTP status of the handshake response (101 on success), 0 before there is one.
  int http_status() const;

  // Binary frames received since the start, and their bytes (cumulative, kept or not).
  std::uint64_t frames_received() const;
  std::uint64_t bytes_received() const;
  std::uint64_t texts_received() const;
  // Header of the newest binary frame received (valid if frames_received() > 0) and its arrival.
  protocol::FrameHeader last_frame_header() const;
  Clock::time_point last_frame_time() const;

  // Called on the io thread for every binary frame as it arrives, before it is kept; an empty
  // function removes the hook. Once on_frame returns, the previous hook is no longer running
  // and will not be called again. The hook must not call on_frame.
  void on_frame(FrameHook hook);

 private:
  struct State;
  void post_send(bool binary, std::string payload);

  ClientEndpoint::Impl& m_endpoint;
  std::shared_ptr<State> m_state;  // shared with the handlers on the io thread
};

}  // namespace drape::net
