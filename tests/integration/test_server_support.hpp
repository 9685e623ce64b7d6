#pragma once
// A whole server inside the test process on an ephemeral port: the served world, its
// simulation thread and the WebSocket server on its own Asio thread, plus a raw HTTP GET.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <thread>

#include "served_world.hpp"
#include "sim_service.hpp"
#include "ws_server.hpp"

namespace drape::test {

struct TestServerOptions {
  int max_clients = 64;
  long max_particles = 1L << 20;
  double rate = 60.0;
  std::string web_dir;
  std::string scene_dir;
};

class TestServer {
 public:
  explicit TestServer(const nlohmann::json& scene, TestServerOptions options = {})
      : m_world(WorldLimits{options.max_particles, options.scene_dir}),
        m_server(net_options(options)),
        m_service(m_world, service_options(options), m_server) {
    if (auto e = protocol::check_object(scene, protocol::scene_def())) throw std::runtime_error(e->message);
    if (auto e = m_world.load_scene(scene)) throw std::runtime_error(e->message);
    m_server.set_sink(&m_service);
    m_server.listen();
    m_service.start();
    m_io = std::thread([this] { m_server.run(); });
  }
  ~TestServer() {
    m_server.shutdown();
    m_io.join();
    m_service.stop();
  }
  std::uint16_t port() const { return m_server.port(); }

 private:
  static net::ServerOptions net_options(const TestServerOptions& o) {
    net::ServerOptions n;
    n.port = 0;
    n.max_clients = o.max_clients;
    n.rate = o.rate;
    n.web_dir = o.web_dir;
    n.handle_signals = false;
    return n;
  }
  static ServiceOptions service_options(const TestServerOptions& o) {
    ServiceOptions s;
    s.rate = o.rate;
    return s;
  }
  ServedWorld m_world;
  net::WsServer m_server;
  SimService m_service;
  std::thread m_io;
};

struct HttpResult {
  int status = 0;
  std::string head;
  std::string body;
};

// Sends `request_target` verbatim in a GET request line (no client-side normalisation).
inline HttpResult http_get(std::uint16_t port, const std::string& request_target, const std::string& method = "GET") {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(port);
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    throw std::runtime_error("cannot connect");
  }
  const std::string request =
      method + " " + request_target + " HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n";
  if (::send(fd, request.data(), request.size(), 0) != static_cast<ssize_t>(request.size())) {
    ::close(fd);
    throw std::runtime_error("cannot send");
  }
  std::string response;
  char buf[65536];
  for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) response.append(buf, static_cast<std::size_t>(n));
  ::close(fd);
  HttpResult r;
  const std::size_t split = response.find("\r\n\r\n");
  r.head = response.substr(0, split);
  r.body = split == std::string::npos ? "" : response.substr(split + 4);
  if (response.size() > 12) r.status = std::stoi(response.substr(9, 3));
  return r;
}

}  // namespace drape::test
