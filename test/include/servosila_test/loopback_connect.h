// A TCP connection to 127.0.0.1:port from a chosen loopback source address (any of
// 127.0.0.0/8, each a peer address of its own to the server), for the connection-flood
// tests. Returns the socket, established, or -1 with *error saying why.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <string>

namespace servosila_test
{
inline int connectFromLoopback(const std::string& source, int port, std::string* error)
{
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0)
  {
    *error = std::string("socket: ") + std::strerror(errno);
    return -1;
  }
  sockaddr_in from{};
  from.sin_family = AF_INET;
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(static_cast<std::uint16_t>(port));
  if (inet_pton(AF_INET, source.c_str(), &from.sin_addr) != 1 || inet_pton(AF_INET, "127.0.0.1", &to.sin_addr) != 1)
  {
    *error = "not an IPv4 address: " + source;
    close(fd);
    return -1;
  }
  // Blocking: established, or refused (a SYN the server's full accept queue dropped is
  // retried by the kernel after a second).
  if (bind(fd, reinterpret_cast<sockaddr*>(&from), sizeof from) != 0 ||
      connect(fd, reinterpret_cast<sockaddr*>(&to), sizeof to) != 0)
  {
    *error = source + " -> 127.0.0.1:" + std::to_string(port) + ": " + std::strerror(errno);
    close(fd);
    return -1;
  }
  return fd;
}
}  // namespace servosila_test
