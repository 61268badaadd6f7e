// Camera frames for display: any of the cameras' encodings (yuv422, yuv422_yuy2,
// bayer_*8, rgb8, bgr8, rgba8, bgra8) and mono8 / mono16 to packed RGB. ROS- and
// Qt-free (the conversions are the grasp core's, OpenCV underneath).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

namespace servosila_engineer
{
namespace gui
{
/// "" on success, else why the frame cannot be shown (an unknown encoding, or a
/// size that does not fit it). big_endian: sensor_msgs/Image's is_bigendian, the
/// byte order of mono16's samples (our camera driver's Y16 is little-endian); the
/// high byte of each sample is shown. Negative sizes, and sizes and steps whose
/// products do not fit, are refused (the arithmetic is 64-bit).
std::string frameToRgb(const std::uint8_t* data, std::size_t size, int width, int height, std::size_t step,
                       const std::string& encoding, bool big_endian, std::vector<std::uint8_t>* rgb);

/// A sensor_msgs/Image as a view receives it, ROS-free: the message's own fields
/// (uint32 sizes, as on the wire), the data not owned.
struct ImageFrame
{
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;  ///< bytes at data
  std::uint32_t width = 0, height = 0, step = 0;
  std::string encoding;
  bool big_endian = false;  ///< is_bigendian
};

/// One camera view's conversion of the frames it receives. Each header is checked
/// first (image::checkImage: what every consumer of sensor_msgs/Image in the package
/// refuses), then the frame is converted by frameToRgb; a refused frame is counted, and
/// the view shows the count and the last reason. Thread-safe: the frames are converted
/// on the ROS side's thread, the counts read by the GUI's.
class FrameConverter
{
public:
  /// "" and *rgb (width * height * 3 bytes, top row first), or why the frame is refused
  /// (counted in refused(); *rgb is then left as it was).
  std::string convert(const ImageFrame& frame, std::vector<std::uint8_t>* rgb);
  /// The header check alone (image::checkImage), counted in refused() if it fails: for
  /// the frames a view drops unconverted because its widgets are behind, so that every
  /// refused frame is counted, not only those converted.
  std::string check(const ImageFrame& frame);
  /// Frames refused since construction.
  std::uint64_t refused() const { return refused_.load(); }
  /// Frames converted since construction.
  std::uint64_t converted() const { return converted_.load(); }
  /// Why the last refused frame was refused ("" if none was).
  std::string lastRefusal() const;

private:
  std::string refuse(std::string why);
  std::atomic<std::uint64_t> refused_{0}, converted_{0};
  mutable std::mutex mutex_;
  std::string last_refusal_;
};

}  // namespace gui
}  // namespace servosila_engineer
