#include "grasp_plots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace servosila_engineer
{
namespace grasp
{
namespace
{
const cv::Scalar kInk(40, 40, 40), kGrid(225, 225, 225);

void text(cv::Mat& m, const std::string& s, cv::Point p, double scale = 0.45, int thick = 1)
{
  cv::putText(m, s, p, cv::FONT_HERSHEY_SIMPLEX, scale, kInk, thick, cv::LINE_AA);
}

std::string fmt(const char* f, double v)
{
  char b[32];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// Axes in a rectangle; maps data to pixels.
struct Axes
{
  cv::Rect r;
  double x0, x1, y0, y1;
  bool logy;
  cv::Point map(double x, double y) const
  {
    const double fy = logy ? (std::log10(y) - y0) / (y1 - y0) : (y - y0) / (y1 - y0);
    return {r.x + static_cast<int>(std::lround((x - x0) / (x1 - x0) * r.width)),
            r.y + r.height - static_cast<int>(std::lround(fy * r.height))};
  }
};

double niceStep(double range)
{
  const double raw = range / 5.0, p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (raw <= m * p)
      return m * p;
  return 10 * p;
}

void frame(cv::Mat& m, const Axes& a, const std::string& xlabel, const std::string& ylabel)
{
  // Grid and ticks.
  const double xs = niceStep(a.x1 - a.x0);
  for (double x = std::ceil(a.x0 / xs) * xs; x <= a.x1 + 1e-12; x += xs)
  {
    const int px = a.map(x, a.logy ? std::pow(10.0, a.y0) : a.y0).x;
    cv::line(m, {px, a.r.y}, {px, a.r.y + a.r.height}, kGrid, 1);
    text(m, std::fabs(xs) >= 1 ? fmt("%.0f", x) : fmt("%.3g", x), {px - 12, a.r.y + a.r.height + 18}, 0.4);
  }
  if (a.logy)
  {
    for (int e = static_cast<int>(std::ceil(a.y0)); e <= static_cast<int>(std::floor(a.y1)); ++e)
    {
      const int py = a.map(a.x0, std::pow(10.0, e)).y;
      cv::line(m, {a.r.x, py}, {a.r.x + a.r.width, py}, kGrid, 1);
      text(m, "1e" + std::to_string(e), {a.r.x - 48, py + 5}, 0.4);
    }
  }
  else
  {
    const double ys = niceStep(a.y1 - a.y0);
    for (double y = std::ceil(a.y0 / ys) * ys; y <= a.y1 + 1e-12; y += ys)
    {
      const int py = a.map(a.x0, y).y;
      cv::line(m, {a.r.x, py}, {a.r.x + a.r.width, py}, kGrid, 1);
      text(m, std::fabs(ys) >= 1 ? fmt("%.0f", y) : fmt("%.3g", y), {a.r.x - 52, py + 5}, 0.4);
    }
  }
  cv::rectangle(m, a.r, kInk, 1);
  text(m, xlabel, {a.r.x + a.r.width / 2 - 30, a.r.y + a.r.height + 38});
  text(m, ylabel, {a.r.x - 5, a.r.y - 10});
}

cv::Scalar colour(const Series& s)
{
  return cv::Scalar(s.b, s.g, s.r);
}

}  // namespace

std::string plotLogLines(const std::string& path, const std::string& title, const std::string& xlabel,
                         const std::string& ylabel, const std::vector<Series>& series, double hline,
                         const std::string& hline_label)
{
  double x0 = 1e300, x1 = -1e300, lo = 1e300, hi = -1e300;
  for (const auto& s : series)
    for (std::size_t i = 0; i < s.x.size(); ++i)
    {
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      if (s.y[i] > 0)
      {
        lo = std::min(lo, s.y[i]);
        hi = std::max(hi, s.y[i]);
      }
    }
  if (hline > 0)
  {
    lo = std::min(lo, hline);
    hi = std::max(hi, hline);
  }
  if (!(x1 > x0) || !(hi >= lo) || lo <= 0)
    return path + ": nothing to plot";
  cv::Mat m(560, 860, CV_8UC3, cv::Scalar(255, 255, 255));
  Axes a{cv::Rect(90, 60, 720, 420), x0, x1, std::floor(std::log10(lo)), std::ceil(std::log10(hi)), true};
  if (a.y1 <= a.y0)
    a.y1 = a.y0 + 1;
  frame(m, a, xlabel, ylabel);
  text(m, title, {90, 30}, 0.6, 1);
  int legend_y = 80;
  for (const auto& s : series)
  {
    std::vector<cv::Point> pts;
    for (std::size_t i = 0; i < s.x.size(); ++i)
      if (s.y[i] > 0)
        pts.push_back(a.map(s.x[i], s.y[i]));
    cv::polylines(m, pts, false, colour(s), 2, cv::LINE_AA);
    cv::line(m, {620, legend_y - 4}, {650, legend_y - 4}, colour(s), 2, cv::LINE_AA);
    text(m, s.name, {658, legend_y});
    legend_y += 20;
  }
  if (hline > 0)
  {
    const int py = a.map(x0, hline).y;
    for (int px = a.r.x; px < a.r.x + a.r.width; px += 12)
      cv::line(m, {px, py}, {std::min(px + 6, a.r.x + a.r.width), py}, cv::Scalar(0, 0, 0), 1);
    text(m, hline_label, {a.r.x + 8, py - 6}, 0.4);
  }
  return cv::imwrite(path, m) ? std::string() : path + ": cannot write";
}

std::string plotScatterPanels(const std::string& path, const std::string& title, const std::vector<Series>& panels)
{
  if (panels.empty())
    return path + ": nothing to plot";
  const int cols = 2, rows = static_cast<int>((panels.size() + 1) / 2), pw = 420, ph = 330;
  cv::Mat m(60 + rows * ph, 40 + cols * pw, CV_8UC3, cv::Scalar(255, 255, 255));
  text(m, title, {40, 30}, 0.6, 1);
  for (std::size_t k = 0; k < panels.size(); ++k)
  {
    const Series& s = panels[k];
    if (s.x.empty())
      continue;
    double lo = std::min(*std::min_element(s.x.begin(), s.x.end()), *std::min_element(s.y.begin(), s.y.end()));
    double hi = std::max(*std::max_element(s.x.begin(), s.x.end()), *std::max_element(s.y.begin(), s.y.end()));
    const double pad = 0.05 * (hi - lo > 0 ? hi - lo : 1.0);
    lo -= pad;
    hi += pad;
    const int cx = 40 + static_cast<int>(k % cols) * pw + 70, cy = 60 + static_cast<int>(k / cols) * ph + 30;
    Axes a{cv::Rect(cx, cy, pw - 110, ph - 90), lo, hi, lo, hi, false};
    frame(m, a, "target", "");
    text(m, s.name, {cx, cy - 10}, 0.5);
    cv::line(m, a.map(lo, lo), a.map(hi, hi), cv::Scalar(160, 160, 160), 1, cv::LINE_AA);
    for (std::size_t i = 0; i < s.x.size(); ++i)
      cv::circle(m, a.map(s.x[i], s.y[i]), 2, colour(s), -1, cv::LINE_AA);
  }
  return cv::imwrite(path, m) ? std::string() : path + ": cannot write";
}

}  // namespace grasp
}  // namespace servosila_engineer
