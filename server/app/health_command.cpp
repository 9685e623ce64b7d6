#include "health_command.hpp"

#include <CLI/CLI.hpp>
#include <asio.hpp>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>

namespace drape {
namespace {

struct HttpAnswer {
  std::string error;  // empty: a whole response arrived
  std::string response;
};

// One HTTP/1.0 GET on loopback or any host, with a deadline over resolve, connect, write and
// read together (the server closes the connection after the body, as HTTP/1.0 asks).
HttpAnswer http_get(const HealthOptions& o, const std::string& path) {
  asio::io_context io;
  asio::ip::tcp::resolver resolver(io);
  asio::ip::tcp::socket socket(io);
  HttpAnswer answer;
  const std::string request = "GET " + path + " HTTP/1.0\r\nHost: " + o.host + "\r\nConnection: close\r\n\r\n";
  std::array<char, 4096> chunk{};
  std::function<void()> read_more = [&] {
    socket.async_read_some(asio::buffer(chunk), [&](std::error_code ec, std::size_t n) {
      answer.response.append(chunk.data(), n);
      if (!ec) return read_more();
      if (ec != asio::error::eof) answer.error = "reading: " + ec.message();
    });
  };
  resolver.async_resolve(o.host, std::to_string(o.port), [&](std::error_code ec, auto endpoints) {
    if (ec) {
      answer.error = "resolving " + o.host + ": " + ec.message();
      return;
    }
    asio::async_connect(socket, endpoints, [&](std::error_code connect_error, const auto&) {
      if (connect_error) {
        answer.error = "connecting: " + connect_error.message();
        return;
      }
      asio::async_write(socket, asio::buffer(request), [&](std::error_code write_error, std::size_t) {
        if (write_error)
          answer.error = "sending: " + write_error.message();
        else
          read_more();
      });
    });
  });
  io.run_for(std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(o.timeout)));
  if (!io.stopped() && answer.error.empty()) answer.error = "no answer within " + std::to_string(o.timeout) + " s";
  return answer;
}

}  // namespace

void add_health_command(CLI::App& app, HealthOptions& o) {
  CLI::App* health = app.add_subcommand("health", "Check a running server's /health: exit 0 if it is ok");
  health->add_option("--host", o.host, "Server address")->capture_default_str();
  health->add_option("--port", o.port, "Server port (or DRAPE_PORT)")
      ->envname("DRAPE_PORT")
      ->check(CLI::Range(1, 65535))
      ->capture_default_str();
  health->add_option("--timeout", o.timeout, "Seconds to wait for the answer")
      ->check(CLI::Range(0.01, 600.0))
      ->capture_default_str();
  health->add_flag("--quiet", o.quiet, "Print nothing");
  health->callback([&o] {
    const int code = check_health(o);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

int check_health(const HealthOptions& o) {
  const HttpAnswer answer = http_get(o, "/health");
  const std::string where = o.host + ":" + std::to_string(o.port);
  if (!answer.error.empty()) {
    if (!o.quiet) std::fprintf(stderr, "drape health: %s: %s\n", where.c_str(), answer.error.c_str());
    return 1;
  }
  const std::size_t body_at = answer.response.find("\r\n\r\n");
  const std::string status_line = answer.response.substr(0, answer.response.find("\r\n"));
  const std::string body = body_at == std::string::npos ? "" : answer.response.substr(body_at + 4);
  if (status_line.rfind("HTTP/1.", 0) != 0 || status_line.find(" 200") == std::string::npos) {
    if (!o.quiet) std::fprintf(stderr, "drape health: %s answered \"%s\"\n", where.c_str(), status_line.c_str());
    return 1;
  }
  const nlohmann::json health = nlohmann::json::parse(body, nullptr, false);
  if (!health.is_object() || health.value("status", "") != "ok") {
    if (!o.quiet) std::fprintf(stderr, "drape health: %s is not ok: %s\n", where.c_str(), body.c_str());
    return 1;
  }
  if (!o.quiet) std::printf("%s\n", body.c_str());
  return 0;
}

}  // namespace drape
