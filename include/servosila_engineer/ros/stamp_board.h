// Recent capture stamps of the cameras in this process, keyed by camera namespace,
// so that one camera of a stereo pair can measure its stamp skew against the other
// without subscribing to it (a subscription would keep the other camera streaming).
// The cameras of launch/cameras.launch share one nodelet manager, hence one board.
#pragma once

#include <array>
#include <cstddef>
#include <map>
#include <mutex>
#include <string>

namespace servosila_engineer
{
class StampBoard
{
public:
  static StampBoard& instance();

  void post(const std::string& camera, double stamp);
  /// The stamp of camera's recent frame nearest to t; false if it has posted none
  /// within max_distance of t.
  bool nearest(const std::string& camera, double t, double max_distance, double* stamp) const;
  void forget(const std::string& camera);

private:
  static constexpr std::size_t kDepth = 16;
  struct Ring
  {
    std::array<double, kDepth> stamps{};
    std::size_t count = 0;
  };
  mutable std::mutex mutex_;
  std::map<std::string, Ring> rings_;
};

}  // namespace servosila_engineer
