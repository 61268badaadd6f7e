// The capture stamp of a video frame, carried inside its H.264 access unit as an SEI
// "user data unregistered" message (ITU-T H.264 D.1.7), so that it survives every
// RTP payloader, jitter buffer and recorder on the way, and players that do not know
// it (VLC, ffplay) ignore it. ROS-free and GStreamer-free: bytes in, bytes out.
//
// Payload: our 16-byte UUID, then the capture stamp in nanoseconds since the Unix
// epoch (uint64, big-endian), then the frame's sequence number at the streamer
// (uint32, big-endian): 28 bytes, one SEI NAL of 36 bytes before emulation
// prevention.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace servosila_engineer
{
namespace stream
{
struct FrameStamp
{
  std::uint64_t stamp_ns = 0;  ///< capture time (header.stamp) in ns since the epoch
  std::uint32_t sequence = 0;  ///< frames the streamer has pushed before this one
};

/// One Annex B NAL unit (start code 00 00 00 01 included) carrying the stamp.
std::vector<std::uint8_t> makeStampSei(const FrameStamp& stamp);

/// Byte offset of the first VCL NAL unit's start code (slice, types 1..5) in an
/// Annex B access unit, or size if there is none.
std::size_t firstVclOffset(const std::uint8_t* data, std::size_t size);

/// Whether an Annex B access unit holds an IDR slice (NAL type 5): a key frame, which
/// references no earlier picture.
bool hasIdrSlice(const std::uint8_t* data, std::size_t size);

/// The access unit with the stamp's SEI inserted before its first VCL NAL unit (an
/// SEI must not follow the picture's slices). An access unit with no VCL NAL unit
/// gets it at the end.
std::vector<std::uint8_t> insertStampSei(const std::uint8_t* data, std::size_t size, const FrameStamp& stamp);

/// Finds our SEI in an Annex B access unit; false if it has none (a stream from
/// another encoder, or a corrupted message: the UUID and the length must match).
bool findStampSei(const std::uint8_t* data, std::size_t size, FrameStamp* stamp);

}  // namespace stream
}  // namespace servosila_engineer
