// The thesis's segmentation and descriptors against analytic shapes and Octave's
// regionprops test vectors (no ROS).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "servosila_engineer/grasp/vision.h"
#include "servosila_engineer/image/convert.h"

using namespace servosila_engineer::grasp;
using namespace servosila_engineer::image;

namespace
{
std::vector<int> labelsOf(const std::vector<std::uint8_t>& mask, int w, int h)
{
  std::vector<int> labels;
  std::vector<std::size_t> areas;
  labelComponents(mask, w, h, &labels, &areas);
  return labels;
}

// An RGB image of one colour with rectangles of another.
struct Canvas
{
  int w, h;
  std::vector<std::uint8_t> rgb;
  Canvas(int width, int height) : w(width), h(height), rgb(static_cast<std::size_t>(3 * width * height), 40) {}
  void fill(int x0, int y0, int x1, int y1, std::uint8_t r, std::uint8_t g, std::uint8_t b)
  {
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x)
      {
        std::uint8_t* p = &rgb[static_cast<std::size_t>(3 * (y * w + x))];
        p[0] = r;
        p[1] = g;
        p[2] = b;
      }
  }
};

}  // namespace

TEST(Hue, MatchesTheThesisRgb2hsl)
{
  EXPECT_NEAR(hue(255, 237, 0), 0.93 / 6.0, 0.002) << "the object's yellow (1, 0.93, 0)";
  EXPECT_DOUBLE_EQ(hue(255, 0, 0), 0.0);
  EXPECT_DOUBLE_EQ(hue(0, 255, 0), 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(hue(0, 0, 255), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(hue(255, 0, 255), 5.0 / 6.0) << "blue wins the tie, as rgb2hsl assigns it last";
  EXPECT_DOUBLE_EQ(hue(255, 0, 128), 1.0 - (128.0 / 255.0) / 6.0) << "negative hues wrap";
  EXPECT_DOUBLE_EQ(hue(90, 90, 90), 0.0);
}

TEST(Regionprops, OctaveEye4)
{
  std::vector<std::uint8_t> mask(16, 0);
  for (int i = 0; i < 4; ++i)
    mask[static_cast<std::size_t>(i * 4 + i)] = 1;
  const auto labels = labelsOf(mask, 4, 4);
  Descriptors d;
  ASSERT_TRUE(regionDescriptors(labels, 4, 4, 1, &d)) << "the diagonal is one 8-connected region";
  EXPECT_NEAR(d.major_axis, 6.4291, 1e-4);
  EXPECT_NEAR(d.minor_axis, 1.1547, 1e-4);
  EXPECT_NEAR(d.eccentricity, 0.98374, 1e-5);
  EXPECT_NEAR(d.orientation, 135.0, 1e-9) << "regionprops' -45, shifted by 180";
  EXPECT_DOUBLE_EQ(d.centroid_x, 2.5);
  EXPECT_DOUBLE_EQ(d.centroid_y, 2.5);
  EXPECT_EQ(d.area, 4u);
}

TEST(Regionprops, OctaveOnes5)
{
  const std::vector<std::uint8_t> mask(25, 1);
  Descriptors d;
  ASSERT_TRUE(regionDescriptors(labelsOf(mask, 5, 5), 5, 5, 1, &d));
  EXPECT_NEAR(d.major_axis, 5.7735, 1e-4);
  EXPECT_NEAR(d.minor_axis, 5.7735, 1e-4);
  EXPECT_NEAR(d.eccentricity, 0.0, 1e-7);
  EXPECT_DOUBLE_EQ(d.orientation, 0.0);
  EXPECT_DOUBLE_EQ(d.axis_ratio, 1.0);
}

TEST(Regionprops, AnalyticRectanglesAndLines)
{
  // A solid w x h rectangle: the variance of 1..w is (w^2 - 1)/12, plus 1/12, so
  // the axes are exactly 2 w / sqrt(3) and 2 h / sqrt(3).
  const int W = 60, H = 50;
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(W * H), 0);
  for (int y = 10; y < 20; ++y)
    for (int x = 5; x < 45; ++x)
      mask[static_cast<std::size_t>(y * W + x)] = 1;
  Descriptors d;
  ASSERT_TRUE(regionDescriptors(labelsOf(mask, W, H), W, H, 1, &d));
  EXPECT_NEAR(d.major_axis, 2.0 * 40 / std::sqrt(3.0), 1e-9);
  EXPECT_NEAR(d.minor_axis, 2.0 * 10 / std::sqrt(3.0), 1e-9);
  EXPECT_NEAR(d.axis_ratio, 4.0, 1e-9);
  EXPECT_NEAR(d.eccentricity, std::sqrt(1.0 - 1.0 / 16.0), 1e-9);
  EXPECT_NEAR(d.orientation, 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(d.centroid_x, 25.5);  // columns 6..45, 1-based
  EXPECT_DOUBLE_EQ(d.centroid_y, 15.5);  // rows 11..20, from the top
  // Upright: 90 degrees.
  std::vector<std::uint8_t> upright(static_cast<std::size_t>(W * H), 0);
  for (int y = 5; y < 45; ++y)
    for (int x = 10; x < 20; ++x)
      upright[static_cast<std::size_t>(y * W + x)] = 1;
  ASSERT_TRUE(regionDescriptors(labelsOf(upright, W, H), W, H, 1, &d));
  EXPECT_NEAR(d.orientation, 90.0, 1e-9);
  // Rising to the right on screen (rows decreasing): +45, regionprops' y points up.
  std::vector<std::uint8_t> rising(static_cast<std::size_t>(W * H), 0);
  for (int i = 0; i < 30; ++i)
    rising[static_cast<std::size_t>((40 - i) * W + 5 + i)] = 1;
  ASSERT_TRUE(regionDescriptors(labelsOf(rising, W, H), W, H, 1, &d));
  EXPECT_NEAR(d.orientation, 45.0, 1e-9);
}

TEST(Components, EightConnectedRasterOrderWithMerges)
{
  // A "U": its arms get different provisional labels, merged by the bottom row;
  // a separate blob and a diagonal neighbour (8-connected).
  const int W = 10, H = 6;
  const char* rows[H] = {"1..1...1..", "1..1....1.", "1..1......", "1111......", "..........", ".......11."};
  std::vector<std::uint8_t> mask;
  for (const char* r : rows)
    for (int x = 0; x < W; ++x)
      mask.push_back(r[x] == '1');
  std::vector<int> labels;
  std::vector<std::size_t> areas;
  ASSERT_EQ(labelComponents(mask, W, H, &labels, &areas), 3);
  EXPECT_EQ(labels[0], 1);
  EXPECT_EQ(labels[3], 1) << "the U's arms are one region";
  EXPECT_EQ(areas[1], 10u);
  EXPECT_EQ(labels[7], 2);
  EXPECT_EQ(labels[18], 2) << "diagonal neighbours are connected";
  EXPECT_EQ(areas[2], 2u);
  EXPECT_EQ(labels[57], 3);
  EXPECT_EQ(areas[3], 2u);
  EXPECT_EQ(labels[4], 0);
}

TEST(Segmentation, LargestYellowRegionOver500Pixels)
{
  Canvas c(200, 120);
  c.fill(20, 20, 80, 40, 255, 237, 0);    // 1200 px of yellow
  c.fill(120, 20, 150, 40, 255, 237, 0);  // 600 px
  c.fill(120, 60, 190, 110, 255, 0, 0);   // red: not in the band
  c.fill(10, 90, 20, 100, 255, 237, 0);   // 100 px: too small
  Descriptors d;
  std::string why;
  std::vector<std::uint8_t> mask;
  ASSERT_TRUE(describeLargestRegion(c.rgb.data(), c.w, c.h, 3 * c.w, SegmentParams(), &d, &why, &mask)) << why;
  EXPECT_EQ(d.area, 1200u);
  EXPECT_DOUBLE_EQ(d.centroid_x, 50.5);
  EXPECT_DOUBLE_EQ(d.centroid_y, 30.5);
  std::size_t on = 0;
  for (auto m : mask)
    on += m;
  EXPECT_EQ(on, 1900u);

  Canvas small(100, 100);
  small.fill(10, 10, 30, 30, 255, 237, 0);  // 400 px
  EXPECT_FALSE(describeLargestRegion(small.rgb.data(), small.w, small.h, 3 * small.w, SegmentParams(), &d, &why));
  EXPECT_NE(why.find("largest 400 px"), std::string::npos) << why;
  // A region of exactly 500 px is not "over 500".
  Canvas edge(100, 100);
  edge.fill(0, 0, 25, 20, 255, 237, 0);
  EXPECT_FALSE(describeLargestRegion(edge.rgb.data(), edge.w, edge.h, 3 * edge.w, SegmentParams(), &d, &why));
}

namespace
{
// The whole step done the plain way: hue() per pixel over the whole image, then
// labelComponents and regionDescriptors of the largest region over min_area.
bool referenceDescribe(const std::vector<std::uint8_t>& rgb, int w, int h, const SegmentParams& p, Descriptors* d)
{
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(w * h));
  for (std::size_t i = 0; i < mask.size(); ++i)
  {
    const double v = hue(rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2]);
    mask[i] = v > p.hue_min && v < p.hue_max;
  }
  std::vector<int> labels;
  std::vector<std::size_t> areas;
  const int n = labelComponents(mask, w, h, &labels, &areas);
  int best = 0;
  for (int k = 1; k <= n; ++k)
    if (areas[static_cast<std::size_t>(k)] > p.min_area && (best == 0 || areas[k] > areas[best]))
      best = k;
  return best > 0 && regionDescriptors(labels, w, h, best, d);
}

}  // namespace

TEST(Segmentation, RegionFinderIsBitExactWithThePlainWay)
{
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> byte(0, 255), coin(0, 3);
  const SegmentParams bands[3] = {SegmentParams(), SegmentParams{0.55, 0.75, 500}, SegmentParams{-0.01, 0.05, 200}};
  RegionFinder finders[3] = {RegionFinder(bands[0]), RegionFinder(bands[1]), RegionFinder(bands[2])};
  int compared = 0;
  for (int frame = 0; frame < 30; ++frame)
  {
    const int w = 160 + frame, h = 120;
    Canvas c(w, h);
    for (auto& v : c.rgb)
      v = static_cast<std::uint8_t>(byte(rng));
    // Blobs in colours that fall in each band, ragged with noise; greys now and then.
    for (int b = 0; b < 4; ++b)
    {
      const int x0 = byte(rng) % (w - 40), y0 = byte(rng) % (h - 40);
      const std::uint8_t colours[4][3] = {{255, 237, 0}, {20, 90, 250}, {90, 90, 90}, {250, 30, 20}};
      const auto* col = colours[coin(rng)];
      for (int y = y0; y < y0 + 20 + b * 5; ++y)
        for (int x = x0; x < x0 + 30; ++x)
          if (coin(rng) != 0)
            std::copy_n(col, 3, &c.rgb[static_cast<std::size_t>(3 * (y * w + x))]);
    }
    std::vector<std::uint8_t> rgba(static_cast<std::size_t>(4 * w * h));
    for (int i = 0; i < w * h; ++i)
    {
      std::copy_n(&c.rgb[static_cast<std::size_t>(3 * i)], 3, &rgba[static_cast<std::size_t>(4 * i)]);
      rgba[static_cast<std::size_t>(4 * i + 3)] = static_cast<std::uint8_t>(byte(rng));
    }
    for (int k = 0; k < 3; ++k)
    {
      Descriptors want, got3, got4;
      const bool found = referenceDescribe(c.rgb, w, h, bands[k], &want);
      ASSERT_EQ(finders[k].describe(c.rgb.data(), w, h, 3 * static_cast<std::size_t>(w), &got3), found)
          << "frame " << frame << " band " << k;
      ASSERT_EQ(finders[k].describe(rgba.data(), w, h, 4 * static_cast<std::size_t>(w), &got4, nullptr, 4), found);
      if (!found)
        continue;
      ++compared;
      for (const Descriptors* got : {&got3, &got4})
      {
        EXPECT_EQ(got->area, want.area);
        const auto a = got->features(), b = want.features();
        for (std::size_t i = 0; i < a.size(); ++i)
          EXPECT_EQ(a[i], b[i]) << "frame " << frame << " band " << k << " descriptor " << i;
      }
    }
  }
  EXPECT_GT(compared, 40) << "most frames should have a region in each band";
}

TEST(Segmentation, RegionFinderRejectsABadLayout)
{
  RegionFinder f;
  std::vector<std::uint8_t> px(100 * 3);
  Descriptors d;
  std::string why;
  EXPECT_FALSE(f.describe(px.data(), 10, 10, 20, &d, &why));
  EXPECT_NE(why.find("stride 20"), std::string::npos) << why;
  EXPECT_FALSE(f.describe(px.data(), 10, 10, 30, &d, &why, 2));
  EXPECT_NE(why.find("2 bytes a pixel"), std::string::npos) << why;
}

namespace
{
std::uint8_t clamp8(double v)
{
  return static_cast<std::uint8_t>(std::max(0.0, std::min(255.0, std::round(v))));
}

// The canvas as a camera would send it. yuv: BT.601 limited range (what V4L2 cameras
// send and OpenCV's YUV 4:2:2 decoders take), chroma of each pixel pair averaged; bayer: each pixel keeps the channel
// its place in the pattern (e.g. "GRBG": first row G R, second B G) sees.
std::vector<std::uint8_t> encode(const Canvas& c, const std::string& encoding)
{
  std::vector<std::uint8_t> out;
  const auto px = [&](int x, int y) { return &c.rgb[static_cast<std::size_t>(3 * (y * c.w + x))]; };
  if (encoding == "bgr8" || encoding == "rgba8")
  {
    for (int i = 0; i < c.w * c.h; ++i)
    {
      const std::uint8_t* p = &c.rgb[static_cast<std::size_t>(3 * i)];
      if (encoding == "bgr8")
        out.insert(out.end(), {p[2], p[1], p[0]});
      else
        out.insert(out.end(), {p[0], p[1], p[2], 255});
    }
  }
  else if (encoding == "yuv422" || encoding == "yuv422_yuy2")
  {
    for (int y = 0; y < c.h; ++y)
      for (int x = 0; x < c.w; x += 2)
      {
        double yy[2], u = 0, v = 0;
        for (int k = 0; k < 2; ++k)
        {
          const std::uint8_t* p = px(x + k, y);
          yy[k] = 16 + 0.257 * p[0] + 0.504 * p[1] + 0.098 * p[2];
          u += 0.5 * (128 - 0.148 * p[0] - 0.291 * p[1] + 0.439 * p[2]);
          v += 0.5 * (128 + 0.439 * p[0] - 0.368 * p[1] - 0.071 * p[2]);
        }
        if (encoding == "yuv422")
          out.insert(out.end(), {clamp8(u), clamp8(yy[0]), clamp8(v), clamp8(yy[1])});
        else
          out.insert(out.end(), {clamp8(yy[0]), clamp8(u), clamp8(yy[1]), clamp8(v)});
      }
  }
  else  // bayer_xxxx8
  {
    const std::string pattern = encoding.substr(6, 4);
    for (int y = 0; y < c.h; ++y)
      for (int x = 0; x < c.w; ++x)
      {
        const char ch = static_cast<char>(std::toupper(pattern[static_cast<std::size_t>(2 * (y % 2) + x % 2)]));
        out.push_back(px(x, y)[ch == 'R' ? 0 : ch == 'G' ? 1 : 2]);
      }
  }
  return out;
}

}  // namespace

TEST(ImageInput, CameraEncodingsSegmentLikeRgb)
{
  Canvas c(320, 240);
  c.fill(0, 0, 320, 240, 120, 120, 120);
  c.fill(100, 80, 180, 150, 255, 237, 0);  // 80 x 70 px of the thesis's yellow
  RegionFinder finder;
  Descriptors want;
  ASSERT_TRUE(finder.describe(c.rgb.data(), c.w, c.h, 3 * c.w, &want));
  ASSERT_EQ(want.area, 80u * 70u);
  for (const std::string enc :
       {"bgr8", "rgba8", "yuv422", "yuv422_yuy2", "bayer_grbg8", "bayer_rggb8", "bayer_bggr8", "bayer_gbrg8"})
  {
    ASSERT_TRUE(isSupportedEncoding(enc));
    const std::vector<std::uint8_t> frame = encode(c, enc);
    const std::size_t step = frame.size() / static_cast<std::size_t>(c.h);
    std::vector<std::uint8_t> rgb;
    const std::string e = toRgb(frame.data(), frame.size(), c.w, c.h, step, enc, &rgb);
    ASSERT_EQ(e, "") << enc;
    // Inside the rectangle the colour comes back (a wrong Bayer pattern swaps red
    // and blue: blue would be high).
    const std::uint8_t* mid = &rgb[static_cast<std::size_t>(3 * (115 * c.w + 140))];
    EXPECT_NEAR(mid[0], 255, 6) << enc;
    EXPECT_NEAR(mid[1], 237, 6) << enc;
    EXPECT_NEAR(mid[2], 0, 6) << enc;
    const std::uint8_t* bg = &rgb[static_cast<std::size_t>(3 * (20 * c.w + 20))];
    EXPECT_NEAR(bg[0], 120, 3) << enc;
    EXPECT_NEAR(bg[2], 120, 3) << enc;
    Descriptors d;
    std::string why;
    ASSERT_TRUE(finder.describe(rgb.data(), c.w, c.h, 3 * c.w, &d, &why)) << enc << ": " << why;
    // Demosaicing and chroma subsampling may move an edge by a pixel.
    EXPECT_NEAR(static_cast<double>(d.area), static_cast<double>(want.area), 2.0 * (80 + 70)) << enc;
    EXPECT_NEAR(d.centroid_x, want.centroid_x, 1.0) << enc;
    EXPECT_NEAR(d.centroid_y, want.centroid_y, 1.0) << enc;
    // Orientation lives on [0, 180): 179.9 is next to 0.
    const double turn = std::fabs(d.orientation - want.orientation);
    EXPECT_LT(std::min(turn, 180.0 - turn), 1.0) << enc << ": " << d.orientation << " against " << want.orientation;
  }
}

TEST(ImageInput, BadFramesGetAReason)
{
  std::vector<std::uint8_t> rgb, data(64 * 48 * 2, 0);
  std::string e = toRgb(data.data(), data.size(), 64, 48, 64, "mono8", &rgb);
  EXPECT_NE(e.find("'mono8' is not supported"), std::string::npos) << e;
  EXPECT_NE(e.find("bayer_grbg8"), std::string::npos) << "the message lists what is supported: " << e;
  e = toRgb(data.data(), data.size(), 64, 48, 100, "yuv422", &rgb);
  EXPECT_NE(e.find("step 100 is less than 64 pixels of 2 bytes"), std::string::npos) << e;
  e = toRgb(data.data(), 1000, 64, 48, 128, "yuv422", &rgb);
  EXPECT_NE(e.find("1000 bytes of data"), std::string::npos) << e;
  e = toRgb(data.data(), data.size(), 63, 48, 128, "yuv422_yuy2", &rgb);
  EXPECT_NE(e.find("even sizes"), std::string::npos) << e;
  EXPECT_EQ(toRgb(data.data(), data.size(), 64, 48, 128, "yuv422", &rgb), "");
  EXPECT_EQ(rgb.size(), 64u * 48u * 3u);
}

TEST(ImageInput, RgbToYuyvMatchesACameraAndSegmentsTheSame)
{
  Canvas c(320, 240);
  c.fill(0, 0, 320, 240, 120, 120, 120);
  c.fill(100, 80, 181, 150, 255, 237, 0);  // an odd width: a pair straddles the edge
  const std::vector<std::uint8_t> want = encode(c, "yuv422_yuy2");
  std::vector<std::uint8_t> got, rgba(static_cast<std::size_t>(4 * c.w * c.h), 0), got4;
  ASSERT_EQ(rgbToYuyv(c.rgb.data(), c.w, c.h, 3 * c.w, 3, &got), "");
  ASSERT_EQ(got.size(), want.size());
  int worst = 0;
  for (std::size_t i = 0; i < got.size(); ++i)
    worst = std::max(worst, std::abs(int(got[i]) - int(want[i])));
  EXPECT_LE(worst, 1) << "against the floating-point BT.601 encoder";
  for (int i = 0; i < c.w * c.h; ++i)
    std::copy_n(&c.rgb[static_cast<std::size_t>(3 * i)], 3, &rgba[static_cast<std::size_t>(4 * i)]);
  ASSERT_EQ(rgbToYuyv(rgba.data(), c.w, c.h, 4 * c.w, 4, &got4), "");
  EXPECT_EQ(got4, got);
  std::vector<std::uint8_t> back;
  ASSERT_EQ(toRgb(got.data(), got.size(), c.w, c.h, 2 * c.w, "yuv422_yuy2", &back), "");
  RegionFinder finder;
  Descriptors a, b;
  ASSERT_TRUE(finder.describe(c.rgb.data(), c.w, c.h, 3 * c.w, &a));
  ASSERT_TRUE(finder.describe(back.data(), c.w, c.h, 3 * c.w, &b));
  EXPECT_NEAR(static_cast<double>(b.area), static_cast<double>(a.area), 2.0 * 70);
  EXPECT_NEAR(b.centroid_x, a.centroid_x, 0.6);
  EXPECT_NEAR(b.centroid_y, a.centroid_y, 0.6);
  EXPECT_NE(rgbToYuyv(c.rgb.data(), 319, c.h, 3 * 319, 3, &got), "") << "odd widths are refused";
}
