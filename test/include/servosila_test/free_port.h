// Shared by the tests that serve on loopback: a free TCP port.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

namespace servosila_test
{
/// A TCP port on 127.0.0.1 that was free a moment ago (bound to port 0, then released).
inline int freePort()
{
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t n = sizeof a;
  const bool ok = fd >= 0 && bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
                  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n) == 0;
  if (fd >= 0)
    close(fd);
  return ok ? ntohs(a.sin_port) : 0;  // 0: the caller's bind fails, with its reason
}

}  // namespace servosila_test
