#include "servosila_engineer/stream/frame_stamp.h"

#include <algorithm>
#include <cstring>

namespace servosila_engineer
{
namespace stream
{
namespace
{
// uuid of "servosila_engineer capture stamp v1" (random, fixed forever).
constexpr std::uint8_t kUuid[16] = {0x5e, 0x7a, 0x0c, 0x1d, 0x93, 0x4b, 0x4f, 0x21,
                                    0xa8, 0x66, 0x2f, 0xd3, 0x0b, 0x71, 0xc4, 0x58};
constexpr std::size_t kPayloadSize = 16 + 8 + 4;
constexpr std::uint8_t kNalSei = 6;
constexpr std::uint8_t kSeiUserDataUnregistered = 5;

// Start of the next start code (00 00 01) at or after i, or size.
std::size_t nextStartCode(const std::uint8_t* d, std::size_t size, std::size_t i)
{
  while (i + 3 <= size)
  {
    if (d[i + 2] > 1)
      i += 3;
    else if (d[i] == 0 && d[i + 1] == 0 && d[i + 2] == 1)
      return i;
    else
      ++i;
  }
  return size;
}

struct Nal
{
  std::size_t start;    // of its start code (a 4-byte one if there is a zero before)
  std::size_t payload;  // first byte after the start code (the NAL header)
  std::size_t end;      // one past its last byte
};

template <typename Fn>
void forEachNal(const std::uint8_t* d, std::size_t size, Fn fn)
{
  std::size_t sc = nextStartCode(d, size, 0);
  while (sc < size)
  {
    const std::size_t payload = sc + 3;
    std::size_t next = nextStartCode(d, size, payload);
    std::size_t end = next;
    // trailing zeros belong to the next (4-byte) start code
    while (end > payload && d[end - 1] == 0 && next < size)
      --end;
    const std::size_t start = (sc > 0 && d[sc - 1] == 0) ? sc - 1 : sc;
    if (!fn(Nal{start, payload, end}))
      return;
    sc = next;
  }
}

void putBe(std::vector<std::uint8_t>* out, std::uint64_t v, int bytes)
{
  for (int i = bytes - 1; i >= 0; --i)
    out->push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}

}  // namespace

std::vector<std::uint8_t> makeStampSei(const FrameStamp& stamp)
{
  // RBSP: payload type, payload size, payload, rbsp_trailing_bits
  std::vector<std::uint8_t> rbsp;
  rbsp.push_back(kSeiUserDataUnregistered);
  rbsp.push_back(static_cast<std::uint8_t>(kPayloadSize));
  rbsp.insert(rbsp.end(), kUuid, kUuid + 16);
  putBe(&rbsp, stamp.stamp_ns, 8);
  putBe(&rbsp, stamp.sequence, 4);
  rbsp.push_back(0x80);
  std::vector<std::uint8_t> nal = {0, 0, 0, 1, kNalSei};
  int zeros = 0;
  for (std::uint8_t b : rbsp)
  {
    if (zeros >= 2 && b <= 3)
    {
      nal.push_back(3);  // emulation prevention
      zeros = 0;
    }
    nal.push_back(b);
    zeros = b == 0 ? zeros + 1 : 0;
  }
  return nal;
}

std::size_t firstVclOffset(const std::uint8_t* data, std::size_t size)
{
  std::size_t found = size;
  forEachNal(data, size,
             [&](const Nal& n)
             {
               if (n.payload < n.end)
               {
                 const int type = data[n.payload] & 0x1F;
                 if (type >= 1 && type <= 5)
                 {
                   found = n.start;
                   return false;
                 }
               }
               return true;
             });
  return found;
}

bool hasIdrSlice(const std::uint8_t* data, std::size_t size)
{
  bool found = false;
  forEachNal(data, size,
             [&](const Nal& n)
             {
               if (n.payload < n.end && (data[n.payload] & 0x1F) == 5)
               {
                 found = true;
                 return false;
               }
               return true;
             });
  return found;
}

std::vector<std::uint8_t> insertStampSei(const std::uint8_t* data, std::size_t size, const FrameStamp& stamp)
{
  const std::vector<std::uint8_t> sei = makeStampSei(stamp);
  const std::size_t at = firstVclOffset(data, size);
  std::vector<std::uint8_t> out;
  out.reserve(size + sei.size());
  out.insert(out.end(), data, data + at);
  out.insert(out.end(), sei.begin(), sei.end());
  out.insert(out.end(), data + at, data + size);
  return out;
}

bool findStampSei(const std::uint8_t* data, std::size_t size, FrameStamp* stamp)
{
  bool ok = false;
  forEachNal(data, size,
             [&](const Nal& n)
             {
               if (n.payload >= n.end)
                 return true;
               const int type = data[n.payload] & 0x1F;
               if (type >= 1 && type <= 5)
                 return false;  // SEI comes before the slices
               if (type != kNalSei)
                 return true;
               // Undo emulation prevention.
               std::vector<std::uint8_t> rbsp;
               rbsp.reserve(n.end - n.payload);
               int zeros = 0;
               for (std::size_t i = n.payload + 1; i < n.end; ++i)
               {
                 const std::uint8_t b = data[i];
                 if (zeros >= 2 && b == 3)
                 {
                   zeros = 0;
                   continue;
                 }
                 rbsp.push_back(b);
                 zeros = b == 0 ? zeros + 1 : 0;
               }
               // SEI messages until the trailing bits.
               std::size_t i = 0;
               while (i < rbsp.size() && rbsp[i] != 0x80)
               {
                 std::size_t ptype = 0, psize = 0;
                 while (i < rbsp.size() && rbsp[i] == 0xFF)
                   ptype += rbsp[i++];
                 if (i >= rbsp.size())
                   return true;
                 ptype += rbsp[i++];
                 while (i < rbsp.size() && rbsp[i] == 0xFF)
                   psize += rbsp[i++];
                 if (i >= rbsp.size())
                   return true;
                 psize += rbsp[i++];
                 if (psize > rbsp.size() - i)
                   return true;  // truncated: not ours
                 if (ptype == kSeiUserDataUnregistered && psize == kPayloadSize &&
                     std::memcmp(&rbsp[i], kUuid, sizeof kUuid) == 0)
                 {
                   const std::uint8_t* p = &rbsp[i + 16];
                   std::uint64_t ns = 0;
                   for (int k = 0; k < 8; ++k)
                     ns = (ns << 8) | p[k];
                   std::uint32_t seq = 0;
                   for (int k = 8; k < 12; ++k)
                     seq = (seq << 8) | p[k];
                   stamp->stamp_ns = ns;
                   stamp->sequence = seq;
                   ok = true;
                   return false;
                 }
                 i += psize;
               }
               return true;
             });
  return ok;
}

}  // namespace stream
}  // namespace servosila_engineer
