#pragma once
// A client of `drape serve` that stops reading, for the tests of slow clients.

#include <cstdint>
#include <string>

namespace drape::test {

// A client that completes the WebSocket handshake on a raw TCP socket (offering drape.1) with a
// small receive buffer (SO_RCVBUF 4 KiB, set before connect) and then never reads again, so that
// the server's sends back up. The handshake (up to 5 s) happens in the constructor.
class StalledClient {
 public:
  StalledClient(const std::string& host, std::uint16_t port);
  ~StalledClient();  // closes the socket
  StalledClient(const StalledClient&) = delete;
  StalledClient& operator=(const StalledClient&) = delete;

  bool handshake_ok() const;  // true if the server answered 101

 private:
  int m_fd = -1;
  bool m_ok = false;
};

}  // namespace drape::test
