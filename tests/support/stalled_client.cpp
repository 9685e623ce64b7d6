#include "stalled_client.hpp"

#include <netdb.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <cstddef>

namespace drape::test {

namespace {

constexpr int kStalledReceiveBuffer = 4096;      // bytes (SO_RCVBUF; Linux doubles it)
constexpr int kStalledTimeout = 5;               // s, for connect, the request and the response
constexpr std::size_t kMaxResponseHead = 16384;  // bytes of the handshake response read at most


bool send_all(int fd, const std::string& data) {
  std::size_t sent = 0;
  while (sent < data.size()) {
    const ssize_t n = ::send(fd, data.data() + sent, data.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) return false;
    sent += static_cast<std::size_t>(n);
  }
  return true;
}

}  // namespace

StalledClient::StalledClient(const std::string& host, std::uint16_t port) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  if (::getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &found) != 0) return;
  for (addrinfo* a = found; a != nullptr && m_fd < 0; a = a->ai_next) {
    const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) continue;
    // The receive buffer must be set before connect: the window scale is agreed in the handshake.
    const int buffer = kStalledReceiveBuffer;
    ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &buffer, sizeof buffer);
    const timeval timeout{kStalledTimeout, 0};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
    ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &timeout, sizeof timeout);
    if (::connect(fd, a->ai_addr, a->ai_addrlen) == 0)
      m_fd = fd;
    else
      ::close(fd);
  }
  ::freeaddrinfo(found);
  if (m_fd < 0) return;
  const std::string request = "GET /ws HTTP/1.1\r\nHost: " + host + ":" + std::to_string(port) +
                              "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                              "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
                              "Sec-WebSocket-Protocol: drape.1\r\n\r\n";
  if (!send_all(m_fd, request)) return;
  // Read the response head a byte at a time, so that nothing after it is consumed.
  std::string head;
  while (head.size() < kMaxResponseHead && (head.size() < 4 || head.compare(head.size() - 4, 4, "\r\n\r\n") != 0)) {
    char c = 0;
    if (::recv(m_fd, &c, 1, 0) != 1) return;
    head.push_back(c);
  }
  m_ok = head.rfind("HTTP/1.1 101", 0) == 0;
}

StalledClient::~StalledClient() {
  if (m_fd >= 0) ::close(m_fd);
}

bool StalledClient::handshake_ok() const { return m_ok; }

}  // namespace drape::test
