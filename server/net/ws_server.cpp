#include "ws_server.hpp"

#include <algorithm>
#include <cstdio>
#include <map>
#include <stdexcept>
#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

#include "frame_codec.hpp"
#include "static_files.hpp"

namespace drape::net {
namespace {

using Server = websocketpp::server<websocketpp::config::asio>;
using MessagePtr = Server::message_ptr;
using Hdl = websocketpp::connection_hdl;
using Opcode = websocketpp::frame::opcode::value;
using nlohmann::json;

// A client gets a new frame only while less than one frame (and at least 64 KiB) waits in its
// queue, so its replies never sit behind more than about a frame.
constexpr std::size_t kMinFrameBufferCap = 64u << 10;
constexpr int kSocketSendBuffer = 128 << 10;  // bytes (the kernel may double it)

// A message framed once for every connection: server frames are unmasked, so the same bytes
// go to each client (websocketpp queues a prepared message without copying it).
MessagePtr prepared(std::string&& payload, Opcode op) {
  using Message = websocketpp::config::asio::message_type;
  auto msg = std::make_shared<Message>(Message::con_msg_man_ptr(), op);
  msg->get_raw_payload().swap(payload);
  const std::size_t size = msg->get_payload().size();
  msg->set_header(websocketpp::frame::prepare_header(websocketpp::frame::basic_header(op, size, true, false),
                                                     websocketpp::frame::extended_header(size)));
  msg->set_prepared(true);
  return msg;
}

std::string error_reply(const json& id, const std::string& command, const protocol::ProtocolError& e) {
  json reply{{"type", "reply"}, {"id", id}, {"ok", false}, {"code", e.code}, {"message", e.message}};
  if (!command.empty()) reply["command"] = command;
  if (!e.field.empty()) reply["field"] = e.field;
  return reply.dump();
}

using Clock = std::chrono::steady_clock;
constexpr auto kFlushInterval = std::chrono::milliseconds(20);      // retry of held-back frames
constexpr auto kHeldReplyTimeout = std::chrono::milliseconds(500);  // a subscribe reply waits at most this

struct Client {
  ClientId id = 0;
  Hdl hdl;
  double rate = 0.0;              // frames/s asked for, at most the server's rate
  double next_index = -1.0;       // frame index from which the next frame may go; < 0: any
  Clock::duration interval{};     // 1 / rate when below the server's rate, else 0 (no limit)
  Clock::time_point last_sent{};  // when frames last went out
  protocol::Encoding encoding = protocol::Encoding::f32;
  bool frames = true;
  bool lagging = false;
  std::uint64_t skipped = 0;
  std::map<ClothId, MessagePtr> pending;  // newest unsent frame of each cloth
  json subscribe_reply;                   // held until the first frame of a new subscription goes out
  Clock::time_point subscribe_time{};     // when it was held
};

}  // namespace

struct WsServer::Impl {
  ServerOptions options;
  Server server;
  CommandSink* sink = nullptr;
  std::map<Hdl, Client, std::owner_less<Hdl>> clients;
  std::map<Hdl, std::string, std::owner_less<Hdl>> rejected;  // connections to close at once, with why
  ClientId next_id = 1;
  std::uint16_t port = 0;
  bool shutting_down = false;
  std::unique_ptr<asio::signal_set> signals;
  Audience audience;

  // What a late joiner is sent: the newest state and topologies (its frames come with the
  // refresh it asks the simulation for).
  MessagePtr state;
  std::map<ClothId, MessagePtr> topologies;
  std::uint32_t last_frame = 0;
  Clock::duration frame_period;
  std::unique_ptr<asio::steady_timer> flush_timer;

  explicit Impl(ServerOptions o)
      : options(std::move(o)),
        frame_period(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / options.rate))) {}

  Server::connection_ptr connection(const Hdl& hdl) {
    websocketpp::lib::error_code ec;
    Server::connection_ptr con = server.get_con_from_hdl(hdl, ec);
    return ec ? nullptr : con;
  }

  void close(const Hdl& hdl, std::uint16_t code, const std::string& reason) {
    websocketpp::lib::error_code ec;
    server.close(hdl, code, reason, ec);
  }

  // Queues a message; a client that has stopped reading is disconnected rather than allowed
  // to hold an unbounded queue.
  void send(const Client& client, const MessagePtr& msg) {
    Server::connection_ptr con = connection(client.hdl);
    if (!con || con->get_state() != websocketpp::session::state::open) return;
    if (con->get_buffered_amount() + msg->get_payload().size() > kHardBufferCap) {
      close(client.hdl, kCloseSlowClient, "send buffer over 64 MiB: the client is not reading");
      return;
    }
    con->send(msg);
  }
  void send_text(const Client& client, std::string text) { send(client, prepared(std::move(text), Opcode::text)); }

  void update_audience(bool refresh) {
    Audience a;
    for (const auto& entry : clients) {
      const Client& c = entry.second;
      ++a.clients;
      if (Server::connection_ptr con = connection(c.hdl)) a.buffered_bytes += con->get_buffered_amount();
      a.lagging += c.lagging ? 1 : 0;
      a.wants_f32 = a.wants_f32 || (c.frames && c.encoding == protocol::Encoding::f32);
      a.wants_q16 = a.wants_q16 || (c.frames && c.encoding == protocol::Encoding::q16);
    }
    const bool same = a.clients == audience.clients && a.lagging == audience.lagging &&
                      a.buffered_bytes == audience.buffered_bytes && a.wants_f32 == audience.wants_f32 &&
                      a.wants_q16 == audience.wants_q16;
    audience = a;
    if ((!same || refresh) && sink != nullptr) sink->set_audience(a, refresh);
  }

  // --- handlers, all on the Asio thread; none lets an exception escape ---

  bool on_validate(Hdl hdl) {
    Server::connection_ptr con = connection(hdl);
    if (!con) return false;
    const std::string resource = con->get_resource();
    if (resource.substr(0, resource.find('?')) != "/ws") {
      con->set_status(websocketpp::http::status_code::not_found);
      con->set_body("the WebSocket endpoint is /ws\n");
      return false;
    }
    const std::vector<std::string>& offered = con->get_requested_subprotocols();
    if (std::find(offered.begin(), offered.end(), protocol::subprotocol()) != offered.end()) {
      con->select_subprotocol(protocol::subprotocol());
      return true;
    }
    // Accept, then close with a reason a browser can read (a refused handshake shows none).
    std::string list;
    for (const std::string& s : offered) list += (list.empty() ? "" : ", ") + s;
    rejected[hdl] = offered.empty() ? "no protocol version offered: connect with subprotocol " + protocol::subprotocol()
                                    : "protocol version mismatch: the server speaks " + protocol::subprotocol() +
                                          ", the client offered " + list;
    return true;
  }

  void on_open(Hdl hdl) {
    if (auto it = rejected.find(hdl); it != rejected.end()) {
      const std::string reason = it->second;
      rejected.erase(it);
      close(hdl, kCloseVersionMismatch, reason);
      return;
    }
    if (shutting_down) return close(hdl, websocketpp::close::status::going_away, "server shutting down");
    if (static_cast<int>(clients.size()) >= options.max_clients)
      return close(hdl, websocketpp::close::status::try_again_later,
                   "server full: at most " + std::to_string(options.max_clients) + " clients (--max-clients)");
    Client& c = clients[hdl];
    c.id = next_id++;
    c.hdl = hdl;
    c.rate = options.rate;
    json hello{{"type", "hello"},
               {"protocol", protocol::subprotocol()},
               {"version", protocol::kVersion},
               {"client", c.id},
               {"rate", options.rate},
               {"encodings", protocol::encoding_names()},
               {"max_message_bytes", protocol::kMaxMessageBytes}};
    send_text(c, hello.dump());
    if (state) send(c, state);
    for (const auto& entry : topologies) send(c, entry.second);
    update_audience(true);  // the next frame carries every cloth
  }

  void on_close(Hdl hdl) {
    rejected.erase(hdl);
    if (clients.erase(hdl) > 0) update_audience(false);
  }

  void on_message(Hdl hdl, Server::message_ptr msg) {
    const auto it = clients.find(hdl);
    if (it == clients.end()) return;
    Client& client = it->second;
    if (msg->get_opcode() != Opcode::text) {
      send_text(client,
                error_reply(nullptr, "",
                            {protocol::code::binary_not_accepted, "the server accepts only text (JSON) messages", ""}));
      return;
    }
    protocol::CheckResult checked = protocol::check_message(msg->get_payload());
    if (!checked.command) return send_text(client, error_reply(checked.id, checked.type, checked.error));
    protocol::Command& command = *checked.command;
    if (command.type() == "subscribe") return subscribe(client, command);
    const json id = command.id;
    const std::string type = command.type();
    if (sink == nullptr || !sink->submit(client.id, std::move(command)))
      send_text(client,
                error_reply(id, type, {protocol::code::busy, "too many commands queued; wait for replies", ""}));
  }

  // Omitted fields keep their values. A new encoding, or frames turned back on, needs every
  // cloth's current frame: the reply then waits for that frame, and carries its index.
  void subscribe(Client& client, const protocol::Command& command) {
    const json& body = command.body;
    const protocol::Encoding before = client.encoding;
    const bool had_frames = client.frames;
    const double rate_before = client.rate;
    if (body.contains("rate")) {
      client.rate = std::min(body["rate"].get<double>(), options.rate);
      client.interval =
          client.rate < options.rate
              ? std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / client.rate))
              : Clock::duration::zero();
    }
    if (body.contains("encoding")) client.encoding = *protocol::parse_encoding(body["encoding"].get<std::string>());
    if (body.contains("frames")) client.frames = body["frames"].get<bool>();
    if (client.rate != rate_before) {  // a new cadence starts with the next frame
      client.next_index = -1.0;
      client.last_sent = Clock::time_point{};
    }
    const bool refresh = client.frames && (client.encoding != before || !had_frames);
    if (refresh) client.pending.clear();
    json reply{{"type", "reply"},        {"id", command.id},    {"ok", true},
               {"command", "subscribe"}, {"rate", client.rate}, {"encoding", protocol::encoding_name(client.encoding)},
               {"frames", client.frames}};
    send_held_reply(client);  // an earlier subscribe still waiting is answered now
    if (refresh) {
      client.subscribe_reply = std::move(reply);
      client.subscribe_time = Clock::now();
    } else if (!command.id.is_null()) {
      reply["frame"] = last_frame + 1;
      send_text(client, reply.dump());
    }
    update_audience(refresh);
  }

  // Answers a held subscribe reply with the next frame index (when its frames are not coming:
  // no cloth, frames turned off, or another subscribe).
  void send_held_reply(Client& client) {
    if (client.subscribe_reply.is_null()) return;
    client.subscribe_reply["frame"] = last_frame + 1;
    if (!client.subscribe_reply["id"].is_null()) send_text(client, client.subscribe_reply.dump());
    client.subscribe_reply = nullptr;
  }

  void on_http(Hdl hdl) {
    Server::connection_ptr con = connection(hdl);
    if (!con) return;
    const std::string method = con->get_request().get_method();
    const std::string target = con->get_resource();
    HttpResponse response;
    if (method != "GET" && method != "HEAD") {
      response = HttpResponse{405, "text/plain; charset=utf-8", "method not allowed: only GET and HEAD\n"};
    } else if (target.substr(0, target.find('?')) == "/health") {
      response = HttpResponse{200, "application/json", sink != nullptr ? sink->health_json() : "{}"};
    } else if (options.web_dir.empty()) {
      response = HttpResponse{404, "text/plain; charset=utf-8", "not found: this server serves no files (--no-web)\n"};
    } else {
      response = serve_static(options.web_dir, target);
    }
    con->set_status(static_cast<websocketpp::http::status_code::value>(response.status));
    con->append_header("Content-Type", response.content_type);
    con->append_header("Cache-Control", "no-cache");
    con->append_header("X-Content-Type-Options", "nosniff");
    con->set_body(method == "HEAD" ? std::string() : std::move(response.body));
  }

  // --- output from the simulation thread, run on the Asio thread ---

  void on_world(WorldUpdate& update) {
    state = prepared(std::move(update.state), Opcode::text);
    std::vector<MessagePtr> changed;
    for (auto& [id, text] : update.topologies) {
      topologies[id] = prepared(std::move(text), Opcode::text);
      changed.push_back(topologies[id]);
    }
    for (ClothId id : update.removed) topologies.erase(id);
    for (auto& entry : clients) {
      Client& c = entry.second;
      // Frames of removed or rebuilt cloths no longer fit any topology.
      for (ClothId id : update.removed) c.pending.erase(id);
      for (const auto& topology : update.topologies) c.pending.erase(topology.first);
      send(c, state);
      for (const MessagePtr& t : changed) send(c, t);
    }
  }

  void on_frames(FrameSet& set) {
    last_frame = set.frame;
    std::vector<std::pair<ClothId, MessagePtr>> f32, q16;
    for (auto& [id, bytes] : set.f32) f32.emplace_back(id, prepared(std::move(bytes), Opcode::binary));
    for (auto& [id, bytes] : set.q16) q16.emplace_back(id, prepared(std::move(bytes), Opcode::binary));
    const Clock::time_point now = Clock::now();
    for (auto& entry : clients) {
      Client& c = entry.second;
      if (!c.frames) continue;
      for (const auto& [id, msg] : c.encoding == protocol::Encoding::f32 ? f32 : q16) {
        MessagePtr& slot = c.pending[id];
        if (slot) ++c.skipped;  // a frame this client never got: the newer one replaces it
        slot = msg;
      }
      try_deliver(c, now);
    }
    update_audience(false);
  }

  // Frames held back by a client's rate or a full buffer go out as soon as they may, even when
  // no new frame comes (a paused server).
  void schedule_flush() {
    flush_timer->expires_after(kFlushInterval);
    flush_timer->async_wait([this](const asio::error_code& error) {
      if (error || shutting_down) return;
      const Clock::time_point now = Clock::now();
      for (auto& entry : clients) {
        Client& c = entry.second;
        if (!c.frames || now - c.subscribe_time > kHeldReplyTimeout) send_held_reply(c);
        if (c.frames) try_deliver(c, now);
      }
      schedule_flush();
    });
  }

  // Delivers a client's pending frames if its rate allows it now. The rate counts frame
  // indices (a client at 10 of 60 frames/s gets every sixth frame, whatever the jitter of their
  // arrival); a client that has waited a whole interval and four periods more also gets its
  // frames, so changes made while paused (a few new indices) still reach it.
  void try_deliver(Client& c, Clock::time_point now) {
    if (c.pending.empty()) return;
    const bool index_due = last_frame >= c.next_index;
    const bool waited = now >= c.last_sent + c.interval + 4 * frame_period;
    if (!index_due && !waited) return;
    if (!deliver(c)) return;
    const double step = options.rate / c.rate;
    // Keep the cadence (fractional steps average out); restart it when far behind.
    c.next_index = c.next_index >= 0 && c.next_index + step > last_frame ? c.next_index + step : last_frame + step;
    c.last_sent = now;
  }

  // Sends the client's pending frames unless its queue already holds about a frame; returns
  // whether they were sent.
  bool deliver(Client& c) {
    Server::connection_ptr con = connection(c.hdl);
    if (!con) return false;
    std::size_t bytes = 0;
    for (const auto& entry : c.pending) bytes += entry.second->get_payload().size();
    if (con->get_buffered_amount() > std::max(bytes, kMinFrameBufferCap)) {
      if (!c.lagging) {
        c.lagging = true;
        send_text(c, json{{"type", "lagging"}, {"lagging", true}, {"skipped", c.skipped}}.dump());
      }
      return false;
    }
    if (!c.subscribe_reply.is_null()) {
      c.subscribe_reply["frame"] = last_frame;
      if (!c.subscribe_reply["id"].is_null()) send_text(c, c.subscribe_reply.dump());
      c.subscribe_reply = nullptr;
    }
    for (const auto& entry : c.pending) send(c, entry.second);
    c.pending.clear();
    if (c.lagging) {
      c.lagging = false;
      send_text(c, json{{"type", "lagging"}, {"lagging", false}, {"skipped", c.skipped}}.dump());
    }
    return true;
  }

  void do_shutdown() {
    if (shutting_down) return;
    shutting_down = true;
    websocketpp::lib::error_code ec;
    server.stop_listening(ec);
    if (signals) signals->cancel();
    if (flush_timer) flush_timer->cancel();
    for (const auto& entry : clients)
      close(entry.first, websocketpp::close::status::going_away, "server shutting down");
  }
};

WsServer::WsServer(ServerOptions options) : m_impl(std::make_unique<Impl>(std::move(options))) {
  Impl& m = *m_impl;
  m.server.clear_access_channels(websocketpp::log::alevel::all);
  // websocketpp reports a client vanishing mid-write as "fatal"; the close handler deals with it.
  m.server.clear_error_channels(websocketpp::log::elevel::all);
  m.server.init_asio();
  m.server.set_reuse_addr(true);
  m.server.set_max_message_size(protocol::kMaxMessageBytes);
  // Small messages (replies, state) go out at once rather than waiting to be coalesced, and
  // the kernel's send buffer stays small: a client that reads slowly then shows up in
  // get_buffered_amount() (and skips to the newest frame) instead of hiding seconds of frames
  // in the socket, ahead of its replies.
  // (The socket init handler runs before the socket is open; the options go on once accepted.)
  m.server.set_tcp_post_init_handler([this](Hdl hdl) {
    Server::connection_ptr con = m_impl->connection(hdl);
    if (!con) return;
    asio::error_code ignored;
    con->get_raw_socket().set_option(asio::ip::tcp::no_delay(true), ignored);
    con->get_raw_socket().set_option(asio::socket_base::send_buffer_size(kSocketSendBuffer), ignored);
  });
  // Every handler catches what it throws: nothing escapes into the Asio loop.
  auto guard = [](const char* what, auto&& f) {
    try {
      f();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "drape serve: %s: %s\n", what, e.what());
    }
  };
  m.server.set_validate_handler([this, guard](Hdl h) {
    bool ok = false;
    guard("handshake", [&] { ok = m_impl->on_validate(h); });
    return ok;
  });
  m.server.set_open_handler([this, guard](Hdl h) { guard("open", [&] { m_impl->on_open(h); }); });
  m.server.set_close_handler([this, guard](Hdl h) { guard("close", [&] { m_impl->on_close(h); }); });
  m.server.set_fail_handler([this, guard](Hdl h) { guard("fail", [&] { m_impl->on_close(h); }); });
  m.server.set_http_handler([this, guard](Hdl h) { guard("http", [&] { m_impl->on_http(h); }); });
  m.server.set_message_handler(
      [this, guard](Hdl h, Server::message_ptr msg) { guard("message", [&] { m_impl->on_message(h, msg); }); });
}

WsServer::~WsServer() = default;

void WsServer::set_sink(CommandSink* sink) { m_impl->sink = sink; }

void WsServer::listen() {
  Impl& m = *m_impl;
  asio::error_code ec;
  const asio::ip::address address = asio::ip::make_address(m.options.bind, ec);
  if (ec) throw std::runtime_error("bad bind address \"" + m.options.bind + "\": " + ec.message());
  m.server.listen(asio::ip::tcp::endpoint(address, m.options.port), ec);
  if (ec)
    throw std::runtime_error("cannot listen on " + m.options.bind + ":" + std::to_string(m.options.port) + ": " +
                             ec.message());
  m.server.start_accept(ec);
  if (ec) throw std::runtime_error("cannot accept connections: " + ec.message());
  m.port = m.server.get_local_endpoint(ec).port();
  m.flush_timer = std::make_unique<asio::steady_timer>(m.server.get_io_service());
  m.schedule_flush();
  if (m.options.handle_signals) {
    m.signals = std::make_unique<asio::signal_set>(m.server.get_io_service(), SIGINT, SIGTERM);
    m.signals->async_wait([this](const asio::error_code& error, int) {
      if (!error) m_impl->do_shutdown();
    });
  }
}

std::uint16_t WsServer::port() const { return m_impl->port; }

void WsServer::run() { m_impl->server.run(); }

void WsServer::shutdown() {
  asio::post(m_impl->server.get_io_service(), [this] { m_impl->do_shutdown(); });
}

void WsServer::reply(ClientId client, std::string text) {
  asio::post(m_impl->server.get_io_service(), [this, client, text = std::move(text)]() mutable {
    for (auto& entry : m_impl->clients)
      if (entry.second.id == client) return m_impl->send_text(entry.second, std::move(text));
  });
}

void WsServer::broadcast(std::string text) {
  asio::post(m_impl->server.get_io_service(), [this, text = std::move(text)]() mutable {
    const MessagePtr msg = prepared(std::move(text), Opcode::text);
    for (auto& entry : m_impl->clients) m_impl->send(entry.second, msg);
  });
}

void WsServer::world_changed(WorldUpdate update) {
  auto shared = std::make_shared<WorldUpdate>(std::move(update));
  asio::post(m_impl->server.get_io_service(), [this, shared] { m_impl->on_world(*shared); });
}

void WsServer::frames(std::shared_ptr<FrameSet> frames) {
  asio::post(m_impl->server.get_io_service(), [this, frames] { m_impl->on_frames(*frames); });
}

}  // namespace drape::net
