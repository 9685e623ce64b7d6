#pragma once
// The network side of `drape serve`: HTTP (the viewer's files and /health) and the WebSocket
// protocol at /ws on one port, on one Asio loop. This header keeps websocketpp out of every
// file but ws_server.cpp.
//
// Per client: the subscribed frame rate and encoding, and a send buffer bounded by
// get_buffered_amount(). When a frame is due and the buffer holds more than about one
// frame, the frame is not queued; the client keeps only the newest pending frame of each
// cloth (latest frame wins) and is told it is lagging. A client whose buffer passes
// kHardBufferCap (it has stopped reading) is disconnected with a reason.

#include <cstdint>
#include <memory>
#include <string>

#include "server_link.hpp"

namespace drape::net {

struct ServerOptions {
  std::string bind = "127.0.0.1";
  std::uint16_t port = 8080;  // 0: any free port (see WsServer::port)
  int max_clients = 64;
  std::string web_dir;         // files served at /; empty: none
  double rate = 60.0;          // the simulation's frame rate, frames/s
  bool handle_signals = true;  // SIGINT and SIGTERM shut the server down
};

constexpr std::size_t kHardBufferCap = 64u << 20;  // bytes queued for one client

// Close codes (PROTOCOL.md, "Connection").
constexpr std::uint16_t kCloseVersionMismatch = 4001;
constexpr std::uint16_t kCloseSlowClient = 4002;

class WsServer : public ServerOutput {
 public:
  explicit WsServer(ServerOptions options);
  ~WsServer() override;
  WsServer(const WsServer&) = delete;
  WsServer& operator=(const WsServer&) = delete;

  void set_sink(CommandSink* sink);  // before run()
  // Binds and listens; throws std::runtime_error with the reason if it cannot.
  void listen();
  std::uint16_t port() const;  // the bound port
  // Runs the Asio loop on the calling thread until shutdown() and every connection closed.
  void run();
  // From any thread: closes every client (1001, "server shutting down") and stops listening.
  void shutdown();

  // ServerOutput, called from the simulation thread.
  void reply(ClientId client, std::string text) override;
  void broadcast(std::string text) override;
  void world_changed(WorldUpdate update) override;
  void frames(std::shared_ptr<FrameSet> frames) override;

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

}  // namespace drape::net
