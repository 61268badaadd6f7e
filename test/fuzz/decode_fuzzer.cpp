// libFuzzer target for the protocol decoders (built with ASan + UBSan by
// scripts/test). Beyond "no crash, no UB" it checks properties:
//  - a decoded packet re-encodes to the same bytes (the 25 unused telemetry bytes
//    excepted);
//  - decoding fails exactly when the length, the frame type or the motor count is
//    wrong;
//  - toDriveUnits never leaves the int16 range and stops on non-finite input.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "servosila_engineer/protocol/packets.h"
#include "servosila_engineer/protocol/si_conversion.h"

using namespace servosila_engineer::protocol;

namespace
{
void check(bool ok)
{
  if (!ok)
  {
    std::abort();  // a property failed: libFuzzer reports the input
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  const std::uint8_t expected_type = size > 0 ? static_cast<std::uint8_t>(data[0] ^ (size & 1)) : 2;
  for (std::uint8_t type : {kDefaultTelemetryFrameType, expected_type})
  {
    const auto t = decodeTelemetry(data, size, type);
    const bool should_pass = size == kTelemetryPacketSize && data[0] == type && data[9] <= kMaxMotors;
    check(t.ok() == should_pass);
    check(t.ok() == t.reason.empty());
    if (t.ok())
    {
      const auto bytes = encodeTelemetry(t.value);
      check(std::memcmp(bytes.data(), data, kTelemetryUnusedOffset) == 0);
    }
  }
  for (std::uint8_t type : {kDefaultControlFrameType, expected_type})
  {
    const auto c = decodeControl(data, size, type);
    check(c.ok() == (size == kControlPacketSize && data[0] == type));
    if (c.ok())
    {
      const auto bytes = encodeControl(c.value);
      check(std::memcmp(bytes.data(), data, kControlPacketSize) == 0);
      driveUnitsOf(c.value, DriveMapping{});  // must not overflow on -32768
    }
  }
  if (size >= 2 * sizeof(double))
  {
    double v = 0, w = 0;
    std::memcpy(&v, data, sizeof(v));
    std::memcpy(&w, data + sizeof(v), sizeof(w));
    const DriveUnits u = toDriveUnits(v, w, SpeedScaling{});
    check(u.non_finite == (!std::isfinite(v) || !std::isfinite(w)));
    check(!u.non_finite || u.isStop());
    check(u.linear >= -kMaxAxisValue && u.linear <= kMaxAxisValue);
    check(u.angular >= -kMaxAxisValue && u.angular <= kMaxAxisValue);
  }
  return 0;
}
