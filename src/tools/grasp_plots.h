// PNG plots for grasp_sim (OpenCV drawing, no plotting library): MSE per epoch on a
// log scale, as the thesis's Figure 80, and target against output scatter panels.
#pragma once

#include <string>
#include <vector>

namespace servosila_engineer
{
namespace grasp
{
struct Series
{
  std::string name;
  std::vector<double> x, y;
  int b = 0, g = 0, r = 0;  ///< colour
};

/// Lines on a log-scaled y axis (values <= 0 are skipped); hline > 0 draws a dashed
/// level (the goal). "" on success.
std::string plotLogLines(const std::string& path, const std::string& title, const std::string& xlabel,
                         const std::string& ylabel, const std::vector<Series>& series, double hline,
                         const std::string& hline_label);

/// A grid of scatter panels, one per series (x = target, y = output), each with the
/// y = x line. "" on success.
std::string plotScatterPanels(const std::string& path, const std::string& title, const std::vector<Series>& panels);

}  // namespace grasp
}  // namespace servosila_engineer
