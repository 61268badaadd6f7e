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

std::vector<std::uint8_t> hueMask(const std::uint8_t* rgb, int width, int height, std::size_t stride,
                                  const SegmentParams& params)
{
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(width) * height, 0);
  for (int y = 0; y < height; ++y)
  {
    const std::uint8_t* p = rgb + static_cast<std::size_t>(y) * stride;
    std::uint8_t* m = mask.data() + static_cast<std::size_t>(y) * width;
    for (int x = 0; x < width; ++x, p += 3)
    {
      // Greys (most of the scene) have hue 0 without a division.
      const double h = (p[0] == p[1] && p[1] == p[2]) ? 0.0 : hue(p[0], p[1], p[2]);
      m[x] = h > params.hue_min && h < params.hue_max ? 1 : 0;
    }
  }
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

bool regionDescriptors(const std::vector<int>& labels, int width, int height, int label, Descriptors* d)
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
      const double dx = x - x0, dy = y - y0;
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
  const double xbar = x0 + 1 + mx, ybar = y0 + 1 + my;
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

bool describeLargestRegion(const std::uint8_t* rgb, int width, int height, std::size_t stride,
                           const SegmentParams& params, Descriptors* d, std::string* why,
                           std::vector<std::uint8_t>* mask_out)
{
  std::vector<std::uint8_t> mask = hueMask(rgb, width, height, stride, params);
  std::vector<int> labels;
  std::vector<std::size_t> areas;
  const int n = labelComponents(mask, width, height, &labels, &areas);
  int best = 0;
  for (int k = 1; k <= n; ++k)
    if (areas[static_cast<std::size_t>(k)] > params.min_area &&
        (best == 0 || areas[static_cast<std::size_t>(k)] > areas[static_cast<std::size_t>(best)]))
      best = k;
  if (mask_out)
    *mask_out = std::move(mask);
  if (best == 0)
  {
    if (why)
    {
      std::size_t largest = 0;
      for (int k = 1; k <= n; ++k)
        largest = std::max(largest, areas[static_cast<std::size_t>(k)]);
      *why = "no region over " + std::to_string(params.min_area) + " px in the hue band (" + std::to_string(n) +
             " regions, the largest " + std::to_string(largest) + " px)";
    }
    return false;
  }
  return regionDescriptors(labels, width, height, best, d);
}

}  // namespace grasp
}  // namespace servosila_engineer
