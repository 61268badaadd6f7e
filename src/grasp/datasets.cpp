#include "servosila_engineer/grasp/datasets.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>

namespace servosila_engineer
{
namespace grasp
{
namespace
{
struct HeightLengths
{
  double height;
  std::vector<double> lengths;
};

// Table 5.
const std::vector<HeightLengths> kTrain = {
    {0.025, {0.03, 0.05, 0.07, 0.09, 0.12, 0.16, 0.20}}, {0.05, {0.03, 0.05, 0.07, 0.09, 0.12, 0.16, 0.20}},
    {0.07, {0.03, 0.05, 0.07, 0.09, 0.12, 0.16, 0.20}},  {0.09, {0.03, 0.05, 0.07, 0.09, 0.12, 0.16, 0.20}},
    {0.12, {0.03, 0.05, 0.07, 0.10, 0.12, 0.16, 0.20}},  {0.16, {0.03, 0.06, 0.09, 0.12, 0.14, 0.16, 0.20}},
    {0.20, {0.03, 0.06, 0.09, 0.12, 0.15, 0.18, 0.20}},
};
// Table 6: known heights, unknown lengths.
const std::vector<HeightLengths> kTest1 = {
    {0.025, {0.04, 0.06, 0.08, 0.11, 0.14, 0.19}}, {0.05, {0.04, 0.06, 0.08, 0.11, 0.14, 0.19}},
    {0.07, {0.04, 0.06, 0.08, 0.11, 0.14, 0.19}},  {0.09, {0.04, 0.06, 0.10, 0.12, 0.15, 0.19}},
    {0.12, {0.04, 0.06, 0.09, 0.13, 0.15, 0.18}},  {0.16, {0.04, 0.07, 0.11, 0.13, 0.17, 0.19}},
    {0.20, {0.04, 0.07, 0.11, 0.13, 0.17, 0.20}},
};
// Table 7: unknown heights and lengths.
const std::vector<HeightLengths> kTest2 = {
    {0.04, {0.04, 0.06, 0.10, 0.13, 0.15, 0.18}}, {0.06, {0.04, 0.06, 0.10, 0.13, 0.15, 0.18}},
    {0.10, {0.04, 0.06, 0.08, 0.10, 0.12, 0.17}}, {0.14, {0.04, 0.06, 0.10, 0.12, 0.14, 0.16}},
    {0.18, {0.04, 0.06, 0.10, 0.15, 0.18, 0.20}},
};

// The training grid: x = 0.25 + 0.12 k, z = 0.3 + 0.1 r.
void onGrid(SceneObject o, std::vector<SceneObject>* out)
{
  for (int r = 0; r < 5; ++r)
    for (int k = 0; k < 5; ++k)
    {
      o.x = 0.25 + 0.12 * k;
      o.z = 0.3 + 0.1 * r;
      out->push_back(o);
    }
}

void atRandom(SceneObject o, int n, std::mt19937_64& rng, std::vector<SceneObject>* out)
{
  // The grid's area (the thesis's random steps were clamped to x <= 0.73, z <= 1.0).
  std::uniform_real_distribution<double> ux(0.25, 0.73), uz(0.3, 0.7);
  for (int i = 0; i < n; ++i)
  {
    o.x = ux(rng);
    o.z = uz(rng);
    out->push_back(o);
  }
}

void boxes(const std::vector<HeightLengths>& table, bool grid, int n, std::mt19937_64& rng,
           std::vector<SceneObject>* out)
{
  for (const auto& hl : table)
    for (double len : hl.lengths)
    {
      SceneObject o;
      o.type = ObjectType::kBox;
      o.height = hl.height;
      o.length = len;
      if (grid)
        onGrid(o, out);
      else
        atRandom(o, n, rng, out);
    }
}

}  // namespace

std::string datasetNames()
{
  return "train, test1, test2, test3, mixed, positions";
}

bool datasetObjects(const std::string& set, std::uint64_t seed, int per_object, std::vector<SceneObject>* objects,
                    std::string* error)
{
  std::mt19937_64 rng(seed);
  objects->clear();
  if (per_object < 1)
  {
    *error = "per_object must be >= 1";
    return false;
  }
  SceneObject cylinder, glass;
  cylinder.type = ObjectType::kCylinder;
  glass.type = ObjectType::kGlass;
  if (set == "train")
  {
    boxes(kTrain, true, 0, rng, objects);
  }
  else if (set == "test1")
  {
    boxes(kTest1, false, per_object, rng, objects);
  }
  else if (set == "test2")
  {
    boxes(kTest2, false, per_object, rng, objects);
  }
  else if (set == "test3")
  {
    const int n = std::max(1, 25 * per_object / 5);
    atRandom(cylinder, n, rng, objects);
    atRandom(glass, n, rng, objects);
  }
  else if (set == "positions")
  {
    // Table 5's boxes, known shapes, at random positions: generalisation over the
    // table alone.
    boxes(kTrain, false, per_object, rng, objects);
  }
  else if (set == "mixed")
  {
    boxes(kTrain, true, 0, rng, objects);
    onGrid(cylinder, objects);
    onGrid(glass, objects);
  }
  else
  {
    *error = "unknown set '" + set + "' (sets: " + datasetNames() + ")";
    return false;
  }
  return true;
}

std::vector<SceneObject> randomSceneObjects(int n, std::uint64_t seed, bool unseen_shapes)
{
  std::vector<std::pair<double, double>> shapes;  // height, length
  for (const auto* table : {&kTrain, &kTest1, &kTest2})
  {
    for (const auto& hl : *table)
      for (double len : hl.lengths)
        shapes.emplace_back(hl.height, len);
    if (!unseen_shapes)
      break;
  }
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> kind(0, 8);
  std::uniform_int_distribution<std::size_t> pick(0, shapes.size() - 1);
  std::uniform_real_distribution<double> ux(0.25, 0.73), uz(0.3, 0.7);
  std::vector<SceneObject> out;
  for (int i = 0; i < n; ++i)
  {
    SceneObject o;
    const int k = kind(rng);
    o.type = k == 7 ? ObjectType::kCylinder : k == 8 ? ObjectType::kGlass : ObjectType::kBox;
    const auto& hl = shapes[pick(rng)];
    o.height = hl.first;
    o.length = hl.second;
    o.x = ux(rng);
    o.z = uz(rng);
    out.push_back(o);
  }
  return out;
}

std::string writeDataFile(const std::string& path, const std::vector<DataRow>& rows, const std::string& comment)
{
  std::ofstream f(path);
  if (!f)
    return path + ": cannot write";
  f << "# " << comment << "\n";
  f << "# centroid_x centroid_y orientation major_axis minor_axis axis_ratio eccentricity x y z roll yaw pitch\n";
  char buf[64];
  for (const auto& r : rows)
  {
    for (double v : r.features)
    {
      std::snprintf(buf, sizeof buf, "%.9g\t", v);
      f << buf;
    }
    const double p[6] = {r.pose.x, r.pose.y, r.pose.z, r.pose.roll, r.pose.yaw, r.pose.pitch};
    for (int i = 0; i < 6; ++i)
    {
      std::snprintf(buf, sizeof buf, i < 5 ? "%.9g\t" : "%.9g\n", p[i]);
      f << buf;
    }
  }
  f.close();
  return f ? std::string() : path + ": write failed";
}

std::string readDataFile(const std::string& path, std::vector<DataRow>* rows)
{
  std::ifstream f(path);
  if (!f)
    return path + ": cannot read";
  rows->clear();
  std::string line;
  int n = 0;
  while (std::getline(f, line))
  {
    ++n;
    if (line.empty() || line[0] == '#')
      continue;
    std::istringstream s(line);
    double v[13];
    int k = 0;
    while (k < 13 && s >> v[k])
      ++k;
    std::string rest;
    if (k != 13 || (s >> rest))
      return path + ":" + std::to_string(n) + ": expected 13 numbers (7 descriptors, x y z roll yaw pitch)";
    for (double x : v)
      if (!std::isfinite(x))
        return path + ":" + std::to_string(n) + ": a value is not finite";
    DataRow r;
    for (int i = 0; i < 7; ++i)
      r.features[static_cast<std::size_t>(i)] = v[i];
    r.pose = GripperPose{v[7], v[8], v[9], v[10], v[11], v[12]};
    rows->push_back(r);
  }
  if (rows->empty())
    return path + ": no data rows";
  return std::string();
}

void toMatrices(const std::vector<DataRow>& rows, Eigen::MatrixXd* x, Eigen::MatrixXd* t)
{
  x->resize(7, static_cast<Eigen::Index>(rows.size()));
  t->resize(4, static_cast<Eigen::Index>(rows.size()));
  for (std::size_t i = 0; i < rows.size(); ++i)
  {
    const auto c = static_cast<Eigen::Index>(i);
    for (int k = 0; k < 7; ++k)
      (*x)(k, c) = rows[i].features[static_cast<std::size_t>(k)];
    (*t)(0, c) = rows[i].pose.x;
    (*t)(1, c) = rows[i].pose.y;
    (*t)(2, c) = rows[i].pose.z;
    (*t)(3, c) = rows[i].pose.roll;
  }
}

std::string toMatrices(const std::vector<DataRow>& rows, const std::vector<std::string>& outputs, Eigen::MatrixXd* x,
                       Eigen::MatrixXd* t)
{
  static const char* const kNames[6] = {"x", "y", "z", "roll", "yaw", "pitch"};
  std::vector<int> column;
  for (const auto& name : outputs)
  {
    int k = 0;
    while (k < 6 && name != kNames[k])
      ++k;
    if (k == 6)
      return "unknown output '" + name + "' (outputs: x, y, z, roll, yaw, pitch)";
    column.push_back(k);
  }
  Eigen::MatrixXd all;
  toMatrices(rows, x, &all);
  t->resize(static_cast<Eigen::Index>(column.size()), static_cast<Eigen::Index>(rows.size()));
  for (std::size_t i = 0; i < rows.size(); ++i)
  {
    const GripperPose& p = rows[i].pose;
    const double v[6] = {p.x, p.y, p.z, p.roll, p.yaw, p.pitch};
    for (std::size_t k = 0; k < column.size(); ++k)
      (*t)(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(i)) = v[column[k]];
  }
  return std::string();
}

}  // namespace grasp
}  // namespace servosila_engineer
