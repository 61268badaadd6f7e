#include "servosila_engineer/transport/udp_socket.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <sstream>

namespace servosila_engineer
{
namespace transport
{
namespace
{
std::string errnoText(const char* call, const std::string& where)
{
  std::ostringstream s;
  s << call << "(" << where << "): " << std::strerror(errno);
  return s.str();
}

}  // namespace

std::string Endpoint::toString() const
{
  std::ostringstream s;
  s << ((address >> 24) & 0xFF) << '.' << ((address >> 16) & 0xFF) << '.' << ((address >> 8) & 0xFF) << '.'
    << (address & 0xFF) << ':' << port;
  return s.str();
}

sockaddr_in Endpoint::toSockaddr() const
{
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_addr.s_addr = htonl(address);
  sa.sin_port = htons(port);
  return sa;
}

Endpoint Endpoint::fromSockaddr(const sockaddr_in& sa)
{
  Endpoint e;
  e.address = ntohl(sa.sin_addr.s_addr);
  e.port = ntohs(sa.sin_port);
  return e;
}

std::string resolveIPv4(const std::string& host, std::uint16_t port, Endpoint* out)
{
  in_addr a{};
  if (inet_pton(AF_INET, host.c_str(), &a) == 1)
  {
    out->address = ntohl(a.s_addr);
    out->port = port;
    return std::string();
  }
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  const int rc = getaddrinfo(host.c_str(), nullptr, &hints, &res);
  if (rc != 0 || res == nullptr)
  {
    return "cannot resolve '" + host + "' to an IPv4 address: " + (rc != 0 ? gai_strerror(rc) : "no result");
  }
  sockaddr_in sa{};
  std::memcpy(&sa, res->ai_addr, sizeof(sa));
  freeaddrinfo(res);
  out->address = ntohl(sa.sin_addr.s_addr);
  out->port = port;
  return std::string();
}

UdpSocket::~UdpSocket()
{
  close();
}

UdpSocket::UdpSocket(UdpSocket&& other) noexcept : fd_(other.fd_)
{
  other.fd_ = -1;
}

UdpSocket& UdpSocket::operator=(UdpSocket&& other) noexcept
{
  if (this != &other)
  {
    close();
    fd_ = other.fd_;
    other.fd_ = -1;
  }
  return *this;
}

std::string UdpSocket::open(const Endpoint& local)
{
  close();
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0)
  {
    return errnoText("socket", local.toString());
  }
  const sockaddr_in sa = local.toSockaddr();
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&sa), sizeof(sa)) != 0)
  {
    std::string e = errnoText("bind", local.toString());
    ::close(fd);
    return e;
  }
  fd_ = fd;
  return std::string();
}

void UdpSocket::close()
{
  if (fd_ >= 0)
  {
    ::close(fd_);
    fd_ = -1;
  }
}

Endpoint UdpSocket::localEndpoint() const
{
  sockaddr_in sa{};
  socklen_t n = sizeof(sa);
  if (fd_ < 0 || ::getsockname(fd_, reinterpret_cast<sockaddr*>(&sa), &n) != 0)
  {
    return Endpoint{};
  }
  return Endpoint::fromSockaddr(sa);
}

std::string UdpSocket::sendTo(const Endpoint& to, const std::uint8_t* data, std::size_t len)
{
  if (fd_ < 0)
  {
    return "sendto(" + to.toString() + "): socket is not open";
  }
  const sockaddr_in sa = to.toSockaddr();
  const ssize_t n = ::sendto(fd_, data, len, MSG_NOSIGNAL, reinterpret_cast<const sockaddr*>(&sa), sizeof(sa));
  if (n < 0)
  {
    return errnoText("sendto", to.toString());
  }
  if (static_cast<std::size_t>(n) != len)
  {
    std::ostringstream s;
    s << "sendto(" << to.toString() << "): sent " << n << " of " << len << " bytes";
    return s.str();
  }
  return std::string();
}

UdpSocket::RecvStatus UdpSocket::receive(std::uint8_t* buffer, std::size_t capacity, std::size_t* len, Endpoint* from,
                                         int timeout_ms, std::string* error)
{
  if (fd_ < 0)
  {
    *error = "recvfrom: socket is not open";
    return RecvStatus::kError;
  }
  pollfd p{};
  p.fd = fd_;
  p.events = POLLIN;
  int rc = 0;
  do
  {
    rc = ::poll(&p, 1, timeout_ms);
  } while (rc < 0 && errno == EINTR);
  if (rc < 0)
  {
    *error = errnoText("poll", localEndpoint().toString());
    return RecvStatus::kError;
  }
  if (rc == 0)
  {
    return RecvStatus::kTimeout;
  }
  sockaddr_in sa{};
  socklen_t sa_len = sizeof(sa);
  // MSG_TRUNC makes recvfrom return the datagram's real length.
  const ssize_t n =
      ::recvfrom(fd_, buffer, capacity, MSG_TRUNC | MSG_DONTWAIT, reinterpret_cast<sockaddr*>(&sa), &sa_len);
  if (n < 0)
  {
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)
    {
      return RecvStatus::kTimeout;
    }
    // ECONNREFUSED: an ICMP port-unreachable for an earlier send (nobody listens
    // on the robot's port yet). Reported, and the caller keeps going.
    *error = errnoText("recvfrom", localEndpoint().toString());
    return RecvStatus::kError;
  }
  *len = static_cast<std::size_t>(n);
  *from = Endpoint::fromSockaddr(sa);
  return RecvStatus::kData;
}

}  // namespace transport
}  // namespace servosila_engineer
