// Model files (YAML): see docs/grasp.md, "grasp model file".
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "robot_view_yaml.h"
#include "servosila_engineer/grasp/mlp.h"

namespace servosila_engineer
{
namespace grasp
{
namespace
{
constexpr const char* kFormat = "servosila_engineer/grasp_mlp";

std::string num(double v)
{
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string list(const Eigen::VectorXd& v)
{
  std::string s = "[";
  for (Eigen::Index i = 0; i < v.size(); ++i)
    s += (i ? ", " : "") + num(v(i));
  return s + "]";
}

// Field readers: every failure names the field.
struct Reader
{
  std::string path;
  std::string error;

  YAML::Node need(const YAML::Node& parent, const std::string& key, const std::string& name)
  {
    if (!error.empty())
      return YAML::Node();
    if (!parent.IsMap() || !parent[key])
    {
      error = path + ": missing field '" + name + "'";
      return YAML::Node();
    }
    return parent[key];
  }
  bool vector(const YAML::Node& n, const std::string& name, Eigen::Index size, Eigen::VectorXd* out)
  {
    if (!error.empty())
      return false;
    if (!n.IsSequence())
    {
      error = path + ": '" + name + "' must be a list of numbers";
      return false;
    }
    if (static_cast<Eigen::Index>(n.size()) != size)
    {
      error = path + ": '" + name + "' has " + std::to_string(n.size()) + " values, expected " + std::to_string(size);
      return false;
    }
    out->resize(size);
    for (std::size_t i = 0; i < n.size(); ++i)
    {
      double v = 0.0;
      try
      {
        v = n[i].as<double>();
      }
      catch (const YAML::Exception&)
      {
        error = path + ": '" + name + "[" + std::to_string(i) + "]' is not a number";
        return false;
      }
      if (!std::isfinite(v))
      {
        error = path + ": '" + name + "[" + std::to_string(i) + "]' is not finite (" + n[i].as<std::string>() + ")";
        return false;
      }
      (*out)(static_cast<Eigen::Index>(i)) = v;
    }
    return true;
  }
  bool matrix(const YAML::Node& n, const std::string& name, Eigen::Index rows, Eigen::Index cols, Eigen::MatrixXd* out)
  {
    if (!error.empty())
      return false;
    if (!n.IsSequence() || static_cast<Eigen::Index>(n.size()) != rows)
    {
      error = path + ": '" + name + "' must be a list of " + std::to_string(rows) + " rows" +
              (n.IsSequence() ? " (it has " + std::to_string(n.size()) + ")" : "");
      return false;
    }
    out->resize(rows, cols);
    for (Eigen::Index r = 0; r < rows; ++r)
    {
      Eigen::VectorXd row;
      if (!vector(n[static_cast<std::size_t>(r)], name + "[" + std::to_string(r) + "]", cols, &row))
        return false;
      out->row(r) = row.transpose();
    }
    return true;
  }
  // A normalisation's min and max (size values each) from root's key.
  void minMax(const YAML::Node& root, const std::string& key, Eigen::Index size, MinMax* out)
  {
    const YAML::Node n = need(root, key, key);
    vector(need(n, "min", key + ".min"), key + ".min", size, &out->min);
    vector(need(n, "max", key + ".max"), key + ".max", size, &out->max);
  }
};

std::string checkFormat(Reader& rd, const YAML::Node& root)
{
  const YAML::Node format = rd.need(root, "format", "format");
  if (!rd.error.empty())
    return rd.error;
  if (!format.IsScalar() || format.as<std::string>() != kFormat)
    return rd.path + ": 'format' is not " + kFormat;
  return std::string();
}

std::string readLayerSizes(Reader& rd, const YAML::Node& root, std::vector<int>* sizes)
{
  const YAML::Node layers = rd.need(root, "layers", "layers");
  if (!rd.error.empty())
    return rd.error;
  const std::string& path = rd.path;
  if (!layers.IsSequence() || layers.size() < 2)
    return path + ": 'layers' must list at least 2 layer sizes";
  for (std::size_t i = 0; i < layers.size(); ++i)
  {
    int v = 0;
    try
    {
      v = layers[i].as<int>();
    }
    catch (const YAML::Exception&)
    {
      return path + ": 'layers[" + std::to_string(i) + "]' is not an integer";
    }
    if (v < 1 || v > 10000)
      return path + ": 'layers[" + std::to_string(i) + "]' = " + std::to_string(v) + " is out of range 1..10000";
    sizes->push_back(v);
  }
  return std::string();
}

// The layers' weights and biases into *net; first, the error of an earlier read.
std::string readWeights(Reader& rd, const YAML::Node& root, const std::vector<int>& sizes, Mlp* net)
{
  const YAML::Node weights = rd.need(root, "weights", "weights");
  if (!rd.error.empty())
    return rd.error;
  if (!weights.IsSequence() || weights.size() + 1 != sizes.size())
    return rd.path + ": 'weights' must hold " + std::to_string(sizes.size() - 1) + " layers";
  for (std::size_t l = 0; l + 1 < sizes.size(); ++l)
  {
    const std::string name = "weights[" + std::to_string(l) + "]";
    Eigen::MatrixXd w;
    Eigen::VectorXd b;
    rd.matrix(rd.need(weights[l], "w", name + ".w"), name + ".w", sizes[l + 1], sizes[l], &w);
    rd.vector(rd.need(weights[l], "b", name + ".b"), name + ".b", sizes[l + 1], &b);
    if (!rd.error.empty())
      return rd.error;
    net->setLayer(static_cast<int>(l), w, b);
  }
  return std::string();
}

// The frame and the names of the output_count outputs, where root gives them.
std::string readFrameAndOutputs(YAML::Node& root, const std::string& path, int output_count, Model* m)
{
  try
  {
    if (root["frame"])
      m->frame = root["frame"].as<std::string>();
    if (root["outputs"])
    {
      const YAML::Node o = root["outputs"];
      if (!o.IsSequence() || static_cast<int>(o.size()) != output_count)
        return path + ": 'outputs' must name " + std::to_string(output_count) + " outputs";
      m->outputs.clear();
      for (std::size_t i = 0; i < o.size(); ++i)
        m->outputs.push_back(o[i].as<std::string>());
    }
    else if (output_count != 4)
    {
      m->outputs.clear();
      for (int i = 0; i < output_count; ++i)
        m->outputs.push_back("output" + std::to_string(i));
    }
  }
  catch (const YAML::Exception&)
  {
    return path + ": 'frame' and 'outputs' must be names";
  }
  if (m->frame.empty())
    return path + ": 'frame' is empty";
  return std::string();
}

// "" unless the normalisation called name has a min above its max.
std::string checkMinNotAboveMax(const std::string& path, const std::string& name, const MinMax& n)
{
  for (Eigen::Index i = 0; i < n.min.size(); ++i)
    if (n.min(i) > n.max(i))
    {
      std::string e = path;
      e += ": " + name + ".min[" + std::to_string(i) + "] is above max";
      return e;
    }
  return std::string();
}

}  // namespace

std::string saveModel(const Model& model, const std::string& path, const std::string& provenance)
{
  const auto& sizes = model.net.sizes();
  std::ostringstream s;
  s << "# A grasp network of servosila_engineer (docs/grasp.md, \"grasp model file\").\n";
  s << "format: " << kFormat << "\nversion: 1\n";
  YAML::Emitter quoted;
  quoted << YAML::DoubleQuoted << provenance;
  s << "provenance: " << quoted.c_str() << "\n";
  s << "layers: [";
  for (std::size_t i = 0; i < sizes.size(); ++i)
    s << (i ? ", " : "") << sizes[i];
  s << "]\nactivations: [";
  for (std::size_t i = 0; i + 1 < sizes.size(); ++i)
    s << (i ? ", " : "") << (i + 2 < sizes.size() ? "tanh" : "linear");
  s << "]\n";
  // The frame, output names and robot view only where they are not the thesis's, so
  // the thesis's model files stay as they were.
  const bool thesis_outputs = model.outputs == std::vector<std::string>{"x", "y", "z", "roll"};
  if (model.frame != kThesisFrame || !thesis_outputs || model.has_robot_view)
  {
    s << "frame: " << model.frame << "  # the targets' frame\n";
    s << "outputs: [";
    for (std::size_t i = 0; i < model.outputs.size(); ++i)
      s << (i ? ", " : "") << model.outputs[i];
    s << "]  # m, m, m, degrees\n";
  }
  if (model.has_robot_view)
    s << "robot_view:  # what the network was trained for (docs/grasp.md, \"the robot's view\")\n"
      << robotViewYaml(model.robot_view, 2) << "\n";
  s << "input_normalization:  # mapminmax to [-1, 1] per feature; min == max passes through\n";
  s << "  min: " << list(model.input.min) << "\n  max: " << list(model.input.max) << "\n";
  s << "output_normalization:\n";
  s << "  min: " << list(model.output.min) << "\n  max: " << list(model.output.max) << "\n";
  s << "weights:  # per layer: w (one list per neuron, one weight per input), b\n";
  for (std::size_t l = 0; l + 1 < sizes.size(); ++l)
  {
    const Eigen::MatrixXd& w = model.net.weights(static_cast<int>(l));
    s << "  - w:\n";
    for (Eigen::Index r = 0; r < w.rows(); ++r)
      s << "      - " << list(w.row(r).transpose()) << "\n";
    s << "    b: " << list(model.net.bias(static_cast<int>(l))) << "\n";
  }
  return writeTextFile(path, s.str());
}

std::string loadModel(const std::string& path, Model* model)
{
  YAML::Node root;
  std::string e = loadYamlFile(path, "cannot read the model file", &root);
  if (!e.empty())
    return e;
  Reader rd{path, ""};
  e = checkFormat(rd, root);
  if (!e.empty())
    return e;
  std::vector<int> sizes;
  e = readLayerSizes(rd, root, &sizes);
  if (!e.empty())
    return e;
  Model m;
  m.net = Mlp(sizes);
  rd.minMax(root, "input_normalization", sizes.front(), &m.input);
  rd.minMax(root, "output_normalization", sizes.back(), &m.output);
  e = readWeights(rd, root, sizes, &m.net);
  if (!e.empty())
    return e;
  if (!rd.error.empty())
    return rd.error;
  // Optional (absent in the thesis's files): the frame, the outputs' names, the robot view.
  e = readFrameAndOutputs(root, path, sizes.back(), &m);
  if (!e.empty())
    return e;
  if (root["robot_view"])
  {
    e = robotViewFromYaml(root["robot_view"], "robot_view.", &m.robot_view);
    if (!e.empty())
      return path + ": " + e;
    m.robot_view.frame = m.frame;
    m.has_robot_view = true;
  }
  e = checkMinNotAboveMax(path, "input_normalization", m.input);
  if (e.empty())
    e = checkMinNotAboveMax(path, "output_normalization", m.output);
  if (!e.empty())
    return e;
  *model = std::move(m);
  return std::string();
}

std::string checkModelFrame(const Model& model, const std::string& frame, const std::string& camera_frame)
{
  if (model.frame != frame)
    return "the model's targets are in '" + model.frame + "', not in '" + frame + "'";
  if (camera_frame.empty())
    return std::string();
  if (!model.has_robot_view)
    return "the model was trained on the thesis's fixed view, not on camera '" + camera_frame + "'";
  if (model.robot_view.camera_frame != camera_frame)
    return "the model was trained on camera '" + model.robot_view.camera_frame + "', not on '" + camera_frame + "'";
  return std::string();
}

double postureDeviation(const Model& model, const std::vector<std::string>& names, const std::vector<double>& positions,
                        std::string* why)
{
  const auto fail = [&](const std::string& w)
  {
    if (why)
      *why = w;
    return std::nan("");
  };
  if (!model.has_robot_view)
    return fail("the model has no observation posture (a thesis model)");
  if (names.size() != positions.size())
    return fail("joint names and positions differ in number");
  const ArmPosture& p = model.robot_view.posture;
  double worst = 0.0;
  for (std::size_t j = 0; j < p.joints.size(); ++j)
  {
    std::size_t k = 0;
    while (k < names.size() && names[k] != p.joints[j])
      ++k;
    if (k == names.size())
      return fail("no position for joint '" + p.joints[j] + "'");
    worst = std::max(worst, std::abs(positions[k] - p.positions[j]));
  }
  return worst;
}

}  // namespace grasp
}  // namespace servosila_engineer
