#include "servosila_engineer/grasp/vision.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace servosila_engineer
{
namespace grasp
{
double hue(std::uint8_t r8, std::uint8_t g8, std::uint8_t b8)
{
  const double r = r8 / 255.0, g = g8 / 255.0, b = b8 / 255.0;
  const double mx = std::max(std::max(r, g), b), mn = std::min(std::min(r, g), b);
  if (mx == mn)
  {
    return 0.0;
  }
  // rgb2hsl assigns red, then green, then blue, later ones overwriting: blue wins ties.
  double h;
  if (mx == b)
    h = (4.0 + (r - g) / (mx - mn)) / 6.0;
  else if (mx == g)
    h = (2.0 + (b - r) / (mx - mn)) / 6.0;
  else
    h = ((g - b) / (mx - mn)) / 6.0;
  if (h < 0.0)
    h += 1.0;
  return h;
}

namespace
{
struct Box
{
  int x0, y0, x1, y1;  ///< inclusive; x0 > x1 when empty
};

// The mask into m (width * height), and the bounding box of its pixels. The pixel
// size is a constant, so that the candidate loop vectorises without gathers.
template <int channels>
Box maskInto(const std::uint8_t* pixels, int width, int height, std::size_t stride, const SegmentParams& params,
             std::uint8_t* m)
{
  Box box{width, height, -1, -1};
  // A hue in (0, 1/3) is exactly "blue is the strict minimum" (the red and yellow
  // sixths and the lower half of green's): a band inside it needs no division for
  // the pixels that fail that test, which are nearly all of them.
  const bool lower_third = params.hue_min >= 0.0 && params.hue_max <= 1.0 / 3.0;
  for (int y = 0; y < height; ++y)
  {
    const std::uint8_t* p = pixels + static_cast<std::size_t>(y) * stride;
    std::uint8_t* row = m + static_cast<std::size_t>(y) * width;
    int first = -1, last = -1;
    // Candidates first, in a loop without branches the compiler vectorises; the hue
    // only where there are any.
    std::uint8_t any = 0;
    if (lower_third)
    {
      for (int x = 0; x < width; ++x)
      {
        const std::uint8_t* q = p + static_cast<std::size_t>(x) * channels;
        row[x] = static_cast<std::uint8_t>((q[2] < q[0]) & (q[2] < q[1]));
        any |= row[x];
      }
    }
    else
    {
      std::fill_n(row, width, std::uint8_t{1});
      any = 1;
    }
    if (!any)
      continue;
    const std::uint8_t grey = 0.0 > params.hue_min && 0.0 < params.hue_max ? 1 : 0;  // greys have hue 0
    for (int x = 0; x < width; ++x)
    {
      if (!row[x])
        continue;
      const std::uint8_t* q = p + static_cast<std::size_t>(x) * channels;
      std::uint8_t on;
      if (q[0] == q[1] && q[1] == q[2])
      {
        on = grey;
      }
      else
      {
        const double h = hue(q[0], q[1], q[2]);
        on = h > params.hue_min && h < params.hue_max ? 1 : 0;
      }
      row[x] = on;
      if (on)
      {
        if (first < 0)
          first = x;
        last = x;
      }
    }
    if (first >= 0)
    {
      box.x0 = std::min(box.x0, first);
      box.x1 = std::max(box.x1, last);
      box.y0 = std::min(box.y0, y);
      box.y1 = y;
    }
  }
  return box;
}

Box maskInto(const std::uint8_t* pixels, int width, int height, std::size_t stride, int channels,
             const SegmentParams& params, std::uint8_t* m)
{
  return channels == 4 ? maskInto<4>(pixels, width, height, stride, params, m)
                       : maskInto<3>(pixels, width, height, stride, params, m);
}

}  // namespace

std::vector<std::uint8_t> hueMask(const std::uint8_t* rgb, int width, int height, std::size_t stride,
                                  const SegmentParams& params)
{
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(width) * height, 0);
  maskInto(rgb, width, height, stride, 3, params, mask.data());
  return mask;
}

namespace
{
int findRoot(std::vector<int>& parent, int a)
{
  while (parent[a] != a)
  {
    parent[a] = parent[parent[a]];
    a = parent[a];
  }
  return a;
}

}  // namespace

int labelComponents(const std::vector<std::uint8_t>& mask, int width, int height, std::vector<int>* labels,
                    std::vector<std::size_t>* areas)
{
  std::vector<int>& lab = *labels;
  lab.assign(static_cast<std::size_t>(width) * height, 0);
  std::vector<int> parent(1, 0);
  // First pass: provisional labels from the four neighbours already visited
  // (west, north-west, north, north-east), with their equivalences.
  for (int y = 0; y < height; ++y)
  {
    for (int x = 0; x < width; ++x)
    {
      const std::size_t i = static_cast<std::size_t>(y) * width + x;
      if (!mask[i])
        continue;
      int best = 0;
      const int nx[4] = {x - 1, x - 1, x, x + 1};
      const int ny[4] = {y, y - 1, y - 1, y - 1};
      for (int k = 0; k < 4; ++k)
      {
        if (nx[k] < 0 || nx[k] >= width || ny[k] < 0)
          continue;
        const int l = lab[static_cast<std::size_t>(ny[k]) * width + nx[k]];
        if (l == 0)
          continue;
        if (best == 0)
        {
          best = l;
        }
        else
        {
          const int a = findRoot(parent, best), b = findRoot(parent, l);
          if (a != b)
            parent[std::max(a, b)] = std::min(a, b);
        }
      }
      if (best == 0)
      {
        best = static_cast<int>(parent.size());
        parent.push_back(best);
      }
      lab[i] = best;
    }
  }
  // Second pass: roots numbered 1..n in raster order of their first pixel.
  std::vector<int> final_label(parent.size(), 0);
  int n = 0;
  areas->assign(1, 0);
  for (auto& l : lab)
  {
    if (l == 0)
      continue;
    const int root = findRoot(parent, l);
    if (final_label[root] == 0)
    {
      final_label[root] = ++n;
      areas->push_back(0);
    }
    l = final_label[root];
    ++(*areas)[static_cast<std::size_t>(l)];
  }
  return n;
}

namespace
{
// regionDescriptors of a window whose top-left pixel is (ox, oy) of the image.
bool windowDescriptors(const std::vector<int>& labels, int width, int height, int label, int ox, int oy, Descriptors* d)
{
  // One pass of raw moments about the region's first pixel (small offsets: no
  // cancellation worth the name at image sizes), then central ones.
  double n = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
  int x0 = -1, y0 = -1;
  for (int y = 0; y < height; ++y)
  {
    const int* row = labels.data() + static_cast<std::size_t>(y) * width;
    for (int x = 0; x < width; ++x)
    {
      if (row[x] != label)
        continue;
      if (x0 < 0)
      {
        x0 = x;
        y0 = y;
      }
      const double dx = x - x0, dy = y - y0;  // the same in the window as in the image
      n += 1;
      sx += dx;
      sy += dy;
      sxx += dx * dx;
      syy += dy * dy;
      sxy += dx * dy;
    }
  }
  if (n == 0)
  {
    return false;
  }
  const double mx = sx / n, my = sy / n;
  const double xbar = (ox + x0) + 1 + mx, ybar = (oy + y0) + 1 + my;
  // Second central moments, with y pointing up as regionprops has it (so uxy changes
  // sign), plus 1/12 for a pixel's own extent.
  sxx = sxx - n * mx * mx;
  syy = syy - n * my * my;
  sxy = -(sxy - n * mx * my);
  const double uxx = sxx / n + 1.0 / 12.0, uyy = syy / n + 1.0 / 12.0, uxy = sxy / n;
  const double common = std::sqrt((uxx - uyy) * (uxx - uyy) + 4.0 * uxy * uxy);
  d->major_axis = 2.0 * std::sqrt(2.0) * std::sqrt(uxx + uyy + common);
  d->minor_axis = 2.0 * std::sqrt(2.0) * std::sqrt(std::max(0.0, uxx + uyy - common));
  const double a = d->major_axis / 2.0, b = d->minor_axis / 2.0;
  d->eccentricity = 2.0 * std::sqrt(std::max(0.0, a * a - b * b)) / d->major_axis;
  double num, den;
  if (uyy > uxx)
  {
    num = uyy - uxx + common;
    den = 2.0 * uxy;
  }
  else
  {
    num = 2.0 * uxy;
    den = uxx - uyy + common;
  }
  double orientation = (num == 0.0 && den == 0.0) ? 0.0 : (180.0 / M_PI) * std::atan(num / den);
  if (orientation < 0.0)
    orientation += 180.0;  // the thesis's shift
  d->orientation = orientation;
  d->centroid_x = xbar;
  d->centroid_y = ybar;
  d->axis_ratio = d->minor_axis > 0.0 ? d->major_axis / d->minor_axis : 0.0;
  d->area = static_cast<std::size_t>(n);
  return true;
}

}  // namespace

bool regionDescriptors(const std::vector<int>& labels, int width, int height, int label, Descriptors* d)
{
  return windowDescriptors(labels, width, height, label, 0, 0, d);
}

bool describeLargestRegion(const std::uint8_t* rgb, int width, int height, std::size_t stride,
                           const SegmentParams& params, Descriptors* d, std::string* why,
                           std::vector<std::uint8_t>* mask_out)
{
  RegionFinder finder(params);
  const bool found = finder.describe(rgb, width, height, stride, d, why);
  if (mask_out)
    *mask_out = finder.mask();
  return found;
}

bool RegionFinder::describe(const std::uint8_t* pixels, int width, int height, std::size_t stride, Descriptors* d,
                            std::string* why, int channels)
{
  if (width <= 0 || height <= 0 || (channels != 3 && channels != 4) ||
      stride < static_cast<std::size_t>(width) * channels)
  {
    if (why)
      *why = "bad image layout (" + std::to_string(width) + "x" + std::to_string(height) + ", " +
             std::to_string(channels) + " bytes a pixel, stride " + std::to_string(stride) + ")";
    return false;
  }
  mask_.resize(static_cast<std::size_t>(width) * height);
  const Box box = maskInto(pixels, width, height, stride, channels, params_, mask_.data());
  int n = 0;
  int best = 0;
  const int ww = box.x1 - box.x0 + 1, wh = box.y1 - box.y0 + 1;
  if (box.x1 >= box.x0)
  {
    // Components and moments in the bounding box only: raster order, and so
    // bwlabel's numbering and the moments' first pixel, are those of the whole image.
    window_.resize(static_cast<std::size_t>(ww) * wh);
    for (int y = 0; y < wh; ++y)
      std::copy_n(mask_.data() + static_cast<std::size_t>(box.y0 + y) * width + box.x0, ww,
                  window_.data() + static_cast<std::size_t>(y) * ww);
    n = labelComponents(window_, ww, wh, &labels_, &areas_);
    for (int k = 1; k <= n; ++k)
      if (areas_[static_cast<std::size_t>(k)] > params_.min_area &&
          (best == 0 || areas_[static_cast<std::size_t>(k)] > areas_[static_cast<std::size_t>(best)]))
        best = k;
  }
  if (best == 0)
  {
    if (why)
    {
      std::size_t largest = 0;
      for (int k = 1; k <= n; ++k)
        largest = std::max(largest, areas_[static_cast<std::size_t>(k)]);
      *why = "no region over " + std::to_string(params_.min_area) + " px in the hue band (" + std::to_string(n) +
             " regions, the largest " + std::to_string(largest) + " px)";
    }
    return false;
  }
  return windowDescriptors(labels_, ww, wh, best, box.x0, box.y0, d);
}

}  // namespace grasp
}  // namespace servosila_engineer
