// A frame number drawn into a raw camera frame as large black and white blocks, so
// that it survives lossy H.264, scaling and colour conversion, and can be read back
// from the decoded RGB image at the far end of a video link. ROS-free.
//
// Layout (fractions of the frame, so any uniform or non-uniform scaling keeps it):
// the width is cut into 22 columns and the height into 16 rows; columns 1..20 of
// rows 1..4 hold the code. 40 bits: the number (32 bits, most significant first)
// and its CRC-8 (polynomial 0x07), 20 bits per data row. Rows 1 and 3 are the data
// rows (white = 1), rows 2 and 4 their inverted copies, so each bit is read by
// comparing a cell with the cell below it: no threshold depends on exposure or on
// the encoder's level shifts. At 744x480 a cell is 34x30 px (9x8 px at 1/4 scale).
// Everything outside the code is a texture of 8x8 px blocks with fine ripples that
// moves by 3 px right and 1 px down per frame, so an encoder has real work.
#pragma once

#include <cstdint>

namespace servosila_engineer
{
namespace camera
{
/// Writes the code for number and the moving texture into a tightly packed frame
/// (packedFrameSize(fourcc, width, height) bytes) of YUYV, UYVY, GREY, RGB3, BGR3
/// or an 8-bit Bayer format (GRBG, RGGB, BGGR, GBRG: every colour site of a cell
/// gets the same value, and the cells' edges are on even pixels, so a demosaiced
/// cell is grey). Any other format, or a frame smaller than 44x32, is left as it is.
void drawFrameCode(std::uint32_t fourcc, std::uint8_t* frame, std::uint32_t width, std::uint32_t height,
                   std::uint32_t number);

/// The number in an RGB8 image (rows step bytes apart) of a frame drawn by
/// drawFrameCode, at any size down to 1/4 of the original, after lossy
/// compression; -1 if there is no valid code (a cell and its inverted copy differ
/// by less than a quarter of black-to-white, or the CRC does not match).
std::int64_t readFrameCode(const std::uint8_t* rgb, std::uint32_t width, std::uint32_t height, std::uint32_t step);

}  // namespace camera
}  // namespace servosila_engineer
