// A small IPv4 UDP socket: bind, send to an endpoint, receive with a timeout.
// ROS-free; errors are returned as strings naming the call and the endpoint,
// nothing throws and nothing exits.
#pragma once

#include <netinet/in.h>

#include <cstddef>
#include <cstdint>
#include <string>

namespace servosila_engineer
{
namespace transport
{
/// An IPv4 address and port, host byte order.
struct Endpoint
{
  std::uint32_t address = 0;  ///< e.g. 0x7F000001 for 127.0.0.1
  std::uint16_t port = 0;

  bool operator==(const Endpoint& o) const { return address == o.address && port == o.port; }
  bool operator!=(const Endpoint& o) const { return !(*this == o); }
  std::string toString() const;  ///< "127.0.0.1:10000"
  sockaddr_in toSockaddr() const;
  static Endpoint fromSockaddr(const sockaddr_in& sa);
};

/// Resolves a dotted IPv4 address or a host name (first IPv4 result) into out.
/// Returns an empty string on success, else the reason.
std::string resolveIPv4(const std::string& host, std::uint16_t port, Endpoint* out);

class UdpSocket
{
public:
  UdpSocket() = default;
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;
  UdpSocket(UdpSocket&& other) noexcept;
  UdpSocket& operator=(UdpSocket&& other) noexcept;

  /// Opens and binds to local (port 0 = any free port). SO_REUSEADDR is not set:
  /// two programs on one port is a configuration error we want to see.
  /// Returns an empty string on success, else the reason.
  std::string open(const Endpoint& local);
  bool isOpen() const { return fd_ >= 0; }
  void close();

  /// The bound address (useful after binding port 0).
  Endpoint localEndpoint() const;

  /// Sends one datagram. Returns an empty string on success, else the reason.
  std::string sendTo(const Endpoint& to, const std::uint8_t* data, std::size_t len);

  enum class RecvStatus
  {
    kData,
    kTimeout,
    kError,
  };

  /// Waits at most timeout_ms (< 0: forever) for one datagram. On kData, *len is
  /// its full length (datagrams longer than capacity are truncated to capacity but
  /// *len still reports the real length, so a too-long packet is detectable) and
  /// *from is the sender. On kError, *error says why.
  RecvStatus receive(std::uint8_t* buffer, std::size_t capacity, std::size_t* len, Endpoint* from, int timeout_ms,
                     std::string* error);

  int fd() const { return fd_; }

private:
  int fd_ = -1;
};

}  // namespace transport
}  // namespace servosila_engineer
