#include "ws_client.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>
#include <utility>
#include <websocketpp/client.hpp>
#include <websocketpp/config/asio_no_tls_client.hpp>

namespace drape::net {
namespace {

using Client = websocketpp::client<websocketpp::config::asio_client>;
using Hdl = websocketpp::connection_hdl;
using MessagePtr = Client::message_ptr;
using Opcode = websocketpp::frame::opcode::value;
using nlohmann::json;

constexpr std::size_t kMaxMessageBytes = 64u << 20;   // bytes; a 256 x 256 cloth's topology is about 3 MB
constexpr std::chrono::seconds kCloseWait{2};         // how long the destructor waits for the closing handshake
constexpr std::chrono::seconds kTerminateWait{1};     // and then for a dropped connection to be gone
constexpr std::chrono::seconds kEndpointStopWait{2};  // how long ~ClientEndpoint lets connections finish
constexpr std::uint64_t kFirstRequestId = 1u << 20;
constexpr int kCloseAbnormal = 1006;

template <typename T>
T get(const char* in, std::size_t offset) {
  T value;
  std::memcpy(&value, in + offset, sizeof(T));
  return value;
}

// The 64-byte header of a binary frame (frame_codec.hpp), without decoding the payload.
std::optional<protocol::FrameHeader> read_header(const std::string& data) {
  static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "frames are little-endian");
  if (data.size() < protocol::kFrameHeaderBytes) return std::nullopt;
  const char* p = data.data();
  if (get<std::uint32_t>(p, 0) != protocol::kFrameMagic) return std::nullopt;
  const std::uint16_t encoding = get<std::uint16_t>(p, 6);
  if (encoding > 1) return std::nullopt;
  protocol::FrameHeader h;
  h.version = get<std::uint16_t>(p, 4);
  h.encoding = static_cast<protocol::Encoding>(encoding);
  h.frame = get<std::uint32_t>(p, 8);
  h.cloth = get<std::uint32_t>(p, 12);
  h.time = get<double>(p, 16);
  h.vertex_count = get<std::uint32_t>(p, 24);
  for (int a = 0; a < 3; ++a) {
    h.lo[a] = get<float>(p, 32 + 4 * static_cast<std::size_t>(a));
    h.hi[a] = get<float>(p, 44 + 4 * static_cast<std::size_t>(a));
  }
  h.flags = get<std::uint32_t>(p, 56);
  return h;
}

// Runs a handler body on the io thread; nothing it throws escapes into the Asio loop.
template <typename F>
void guarded(const char* what, F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ws_client: %s: %s\n", what, e.what());
  }
}

}  // namespace

// --- ClientEndpoint ---

struct ClientEndpoint::Impl {
  Client client;
  std::thread thread;
  std::mutex mutex;
  std::condition_variable stopped_cv;
  bool stopped = false;  // the io thread's run() has returned for good

  template <typename F>
  void post(F&& f) {
    asio::post(client.get_io_service(), std::forward<F>(f));
  }

  void run() {
    for (;;) {
      try {
        client.run();
        break;
      } catch (const std::exception& e) {
        std::fprintf(stderr, "ws_client: io thread: %s\n", e.what());
      }
    }
    {
      std::lock_guard<std::mutex> lock(mutex);
      stopped = true;
    }
    stopped_cv.notify_all();
  }
};

ClientEndpoint::ClientEndpoint() : m_impl(std::make_unique<Impl>()) {
  Client& c = m_impl->client;
  c.clear_access_channels(websocketpp::log::alevel::all);
  c.clear_error_channels(websocketpp::log::elevel::all);
  c.init_asio();
  c.set_max_message_size(kMaxMessageBytes);
  Impl* impl = m_impl.get();
  // Commands are small: send them at once rather than behind Nagle's algorithm. This must be
  // the TCP post-init hook: websocketpp calls the socket init handler before the socket is
  // opened, where setting an option fails.
  c.set_tcp_post_init_handler([impl](Hdl h) {
    websocketpp::lib::error_code ec;
    Client::connection_ptr con = impl->client.get_con_from_hdl(h, ec);
    asio::error_code ignored;
    if (con) con->get_raw_socket().set_option(asio::ip::tcp::no_delay(true), ignored);
  });
  c.start_perpetual();
  m_impl->thread = std::thread([impl] { impl->run(); });
}

ClientEndpoint::~ClientEndpoint() {
  Impl& m = *m_impl;
  m.client.stop_perpetual();
  {
    std::unique_lock<std::mutex> lock(m.mutex);
    m.stopped_cv.wait_for(lock, kEndpointStopWait, [&m] { return m.stopped; });
  }
  m.client.stop();  // connections still open are dropped
  m.thread.join();
}

// --- WsClient ---

struct WsClient::State {
  struct Entry {
    std::uint64_t seq = 0;  // arrival order
    Received message;
    std::optional<json> parsed;  // text messages, once a wait_json has looked at it
  };
  enum class Phase { connecting, open, closed };

  mutable std::mutex mutex;
  std::condition_variable cv;
  Phase phase = Phase::connecting;
  bool opened = false;  // the handshake completed (the connection may have closed since)
  int http_status = 0;
  CloseInfo close_info;
  std::vector<std::pair<Opcode, std::string>> unsent;  // sent before the connection opened
  std::deque<Entry> kept;
  std::uint64_t next_seq = 1;
  bool keep_frames = true;
  std::uint64_t frames = 0;
  std::uint64_t bytes = 0;
  std::uint64_t texts = 0;
  protocol::FrameHeader last_header;
  Clock::time_point last_frame_time;

  std::mutex hook_mutex;  // held while the hook runs
  FrameHook hook;

  std::atomic<std::uint64_t> next_id{kFirstRequestId};
  Hdl hdl;  // only touched on the io thread

  // --- on the io thread ---

  void connect(Client& client, const std::string& uri, const std::string& subprotocol,
               const std::shared_ptr<State>& self) {
    websocketpp::lib::error_code ec;
    Client::connection_ptr con = client.get_connection(uri, ec);
    if (!ec && !subprotocol.empty()) con->add_subprotocol(subprotocol, ec);
    if (ec) return fail_now("cannot connect to " + uri + ": " + ec.message());
    con->set_open_handler([self, &client](Hdl h) { guarded("open", [&] { self->on_open(client, h); }); });
    con->set_fail_handler([self, &client](Hdl h) { guarded("fail", [&] { self->on_fail(client, h); }); });
    con->set_close_handler([self, &client](Hdl h) { guarded("close", [&] { self->on_close(client, h); }); });
    con->set_message_handler([self](Hdl, MessagePtr msg) { guarded("message", [&] { self->on_message(msg); }); });
    hdl = con->get_handle();
    client.connect(con);
  }

  void fail_now(std::string why) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      phase = Phase::closed;
      close_info = CloseInfo{kCloseAbnormal, std::move(why)};
    }
    cv.notify_all();
  }

  void on_open(Client& client, Hdl h) {
    websocketpp::lib::error_code ec;
    Client::connection_ptr con = client.get_con_from_hdl(h, ec);
    std::vector<std::pair<Opcode, std::string>> queued;
    {
      std::lock_guard<std::mutex> lock(mutex);
      phase = Phase::open;
      opened = true;
      if (con) http_status = static_cast<int>(con->get_response().get_status_code());
      queued.swap(unsent);
    }
    cv.notify_all();
    if (con)
      for (auto& [op, payload] : queued) con->send(payload, op);
  }

  void on_fail(Client& client, Hdl h) {
    websocketpp::lib::error_code ec;
    Client::connection_ptr con = client.get_con_from_hdl(h, ec);
    {
      std::lock_guard<std::mutex> lock(mutex);
      phase = Phase::closed;
      close_info.code = kCloseAbnormal;
      close_info.reason = "handshake failed";
      if (con) {
        http_status = static_cast<int>(con->get_response().get_status_code());
        close_info.reason += ": " + con->get_ec().message();
        if (http_status != 0) close_info.reason += " (HTTP status " + std::to_string(http_status) + ")";
      }
      unsent.clear();
    }
    cv.notify_all();
  }

  void on_close(Client& client, Hdl h) {
    websocketpp::lib::error_code ec;
    Client::connection_ptr con = client.get_con_from_hdl(h, ec);
    {
      std::lock_guard<std::mutex> lock(mutex);
      phase = Phase::closed;
      if (con) {
        close_info.code = con->get_remote_close_code();
        close_info.reason = con->get_remote_close_reason();
      } else {
        close_info.code = kCloseAbnormal;
      }
    }
    cv.notify_all();
  }

  void on_message(const MessagePtr& msg) {
    const Clock::time_point at = Clock::now();
    const bool binary = msg->get_opcode() == Opcode::binary;
    std::optional<protocol::FrameHeader> header;
    if (binary) {
      header = read_header(msg->get_payload());
      std::lock_guard<std::mutex> lock(hook_mutex);
      if (hook && header) hook(*header, at);
    }
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (binary) {
        ++frames;
        bytes += msg->get_payload().size();
        if (header) {
          last_header = *header;
          last_frame_time = at;
        }
        if (!keep_frames) return;
      } else {
        ++texts;
      }
      Entry entry;
      entry.seq = next_seq++;
      entry.message.binary = binary;
      entry.message.data.swap(msg->get_raw_payload());
      entry.message.at = at;
      kept.push_back(std::move(entry));
    }
    cv.notify_all();
  }

  // --- on any thread ---

  // Waits for the first kept entry, in arrival order, that match accepts; removes it.
  template <typename Match>
  std::optional<Entry> wait(Match&& match, std::chrono::milliseconds timeout) {
    const Clock::time_point deadline = Clock::now() + timeout;
    std::unique_lock<std::mutex> lock(mutex);
    std::uint64_t scanned = 0;  // entries up to this seq have been looked at
    for (;;) {
      auto it = std::partition_point(kept.begin(), kept.end(), [scanned](const Entry& e) { return e.seq <= scanned; });
      for (; it != kept.end(); ++it) {
        scanned = it->seq;
        if (match(*it)) {
          Entry found = std::move(*it);
          kept.erase(it);
          return found;
        }
      }
      if (phase == Phase::closed) return std::nullopt;  // nothing more will come
      if (Clock::now() >= deadline) return std::nullopt;
      cv.wait_until(lock, deadline);
    }
  }
};

WsClient::WsClient(ClientEndpoint& endpoint, const std::string& host, std::uint16_t port,
                           const std::string& subprotocol, const std::string& resource)
    : m_endpoint(*endpoint.m_impl), m_state(std::make_shared<State>()) {
  const std::string uri = "ws://" + host + ":" + std::to_string(port) + resource;
  ClientEndpoint::Impl* impl = &m_endpoint;
  m_endpoint.post([impl, state = m_state, uri, subprotocol] {
    guarded("connect", [&] { state->connect(impl->client, uri, subprotocol, state); });
  });
}

WsClient::~WsClient() {
  on_frame(nullptr);
  if (wait_closed(std::chrono::milliseconds(0))) return;
  close();
  if (wait_closed(kCloseWait)) return;
  ClientEndpoint::Impl* impl = &m_endpoint;
  m_endpoint.post([impl, state = m_state] {
    websocketpp::lib::error_code ec;
    Client::connection_ptr con = impl->client.get_con_from_hdl(state->hdl, ec);
    if (con) con->terminate(websocketpp::error::make_error_code(websocketpp::error::general));
  });
  wait_closed(kTerminateWait);
}

bool WsClient::wait_open(std::chrono::milliseconds timeout) {
  State& s = *m_state;
  std::unique_lock<std::mutex> lock(s.mutex);
  s.cv.wait_for(lock, timeout, [&s] { return s.opened || s.phase == State::Phase::closed; });
  return s.opened;
}

void WsClient::post_send(bool binary, std::string payload) {
  ClientEndpoint::Impl* impl = &m_endpoint;
  const Opcode op = binary ? Opcode::binary : Opcode::text;
  m_endpoint.post([impl, state = m_state, op, payload = std::move(payload)]() mutable {
    guarded("send", [&] {
      {
        std::lock_guard<std::mutex> lock(state->mutex);
        if (state->phase == State::Phase::closed) return;
        if (state->phase == State::Phase::connecting) {
          state->unsent.emplace_back(op, std::move(payload));
          return;
        }
      }
      websocketpp::lib::error_code ec;
      Client::connection_ptr con = impl->client.get_con_from_hdl(state->hdl, ec);
      if (con) con->send(payload, op);
    });
  });
}

void WsClient::send_text(std::string text) { post_send(false, std::move(text)); }
void WsClient::send_binary(std::string bytes) { post_send(true, std::move(bytes)); }

void WsClient::set_keep_frames(bool keep) {
  std::lock_guard<std::mutex> lock(m_state->mutex);
  m_state->keep_frames = keep;
}

std::optional<Received> WsClient::wait_for(const std::function<bool(const Received&)>& pred,
                                               std::chrono::milliseconds timeout) {
  std::optional<State::Entry> entry =
      m_state->wait([&pred](const State::Entry& e) { return !pred || pred(e.message); }, timeout);
  if (!entry) return std::nullopt;
  return std::move(entry->message);
}

std::optional<nlohmann::json> WsClient::wait_json(const std::string& type, std::chrono::milliseconds timeout,
                                                      const std::function<bool(const nlohmann::json&)>& pred) {
  const std::string quoted = json(type).dump();  // a message of that type holds this text
  auto match = [&](State::Entry& e) {
    if (e.message.binary) return false;
    if (!e.parsed) {
      if (e.message.data.find(quoted) == std::string::npos) return false;
      e.parsed = json::parse(e.message.data, nullptr, false);  // a discarded value if it is not JSON
    }
    const json& j = *e.parsed;
    if (!j.is_object()) return false;
    const auto t = j.find("type");
    if (t == j.end() || !t->is_string() || t->get_ref<const std::string&>() != type) return false;
    return !pred || pred(j);
  };
  std::optional<State::Entry> entry = m_state->wait(match, timeout);
  if (!entry) return std::nullopt;
  return std::move(entry->parsed);
}

std::optional<nlohmann::json> WsClient::request(nlohmann::json command, std::chrono::milliseconds timeout) {
  const std::uint64_t id = m_state->next_id++;
  command["id"] = id;
  send_text(command.dump());
  return wait_json("reply", timeout, [id](const json& j) {
    const auto it = j.find("id");
    return it != j.end() && it->is_number_integer() && *it == id;
  });
}

std::optional<protocol::DecodedFrame> WsClient::wait_frame(
    std::chrono::milliseconds timeout, const std::function<bool(const protocol::DecodedFrame&)>& pred) {
  std::optional<protocol::DecodedFrame> decoded;
  auto match = [&](const State::Entry& e) {
    if (!e.message.binary) return false;
    std::optional<protocol::DecodedFrame> d = protocol::decode_frame(e.message.data.data(), e.message.data.size());
    if (!d || (pred && !pred(*d))) return false;
    decoded = std::move(d);
    return true;
  };
  if (!m_state->wait(match, timeout)) return std::nullopt;
  return decoded;
}

std::vector<Received> WsClient::take_all() {
  std::vector<Received> all;
  std::lock_guard<std::mutex> lock(m_state->mutex);
  all.reserve(m_state->kept.size());
  for (State::Entry& e : m_state->kept) all.push_back(std::move(e.message));
  m_state->kept.clear();
  return all;
}

std::optional<CloseInfo> WsClient::wait_closed(std::chrono::milliseconds timeout) {
  State& s = *m_state;
  std::unique_lock<std::mutex> lock(s.mutex);
  if (!s.cv.wait_for(lock, timeout, [&s] { return s.phase == State::Phase::closed; })) return std::nullopt;
  return s.close_info;
}

void WsClient::close(int code, const std::string& reason) {
  ClientEndpoint::Impl* impl = &m_endpoint;
  m_endpoint.post([impl, state = m_state, code, reason] {
    guarded("close", [&] {
      websocketpp::lib::error_code ec;
      Client::connection_ptr con = impl->client.get_con_from_hdl(state->hdl, ec);
      if (!con) return;
      if (con->get_state() == websocketpp::session::state::connecting) {
        con->terminate(websocketpp::error::make_error_code(websocketpp::error::general));
      } else {
        con->close(static_cast<websocketpp::close::status::value>(code), reason, ec);
      }
    });
  });
}

bool WsClient::is_open() const {
  std::lock_guard<std::mutex> lock(m_state->mutex);
  return m_state->phase == State::Phase::open;
}

int WsClient::http_status() const {
  std::lock_guard<std::mutex> lock(m_state->mutex);
  return m_state->http_status;
}

std::uint64_t WsClient::frames_received() const {
  std::lock_guard<std::mutex> lock(m_state->mutex);
  return m_state->frames;
}

std::uint64_t WsClient::bytes_received() const {
  std::lock_guard<std::mutex> lock(m_state->mutex);
  return m_state->bytes;
}

std::uint64_t WsClient::texts_received() const {
  std::lock_guard<std::mutex> lock(m_state->mutex);
  return m_state->texts;
}

protocol::FrameHeader WsClient::last_frame_header() const {
  std::lock_guard<std::mutex> lock(m_state->mutex);
  return m_state->last_header;
}

Clock::time_point WsClient::last_frame_time() const {
  std::lock_guard<std::mutex> lock(m_state->mutex);
  return m_state->last_frame_time;
}

void WsClient::on_frame(FrameHook hook) {
  std::lock_guard<std::mutex> lock(m_state->hook_mutex);
  m_state->hook.swap(hook);
}

}  // namespace drape::net
