// grasp_sim: the thesis's grasp experiment from the command line, ROS-free.
//   grasp_sim dataset  --set train|test1|test2|test3|mixed|positions --out FILE [--seed N] [--per-object N]
//                      [--snapshots DIR] [--gripper]
//   grasp_sim train    --data FILE --model OUT [--seed N] [--log CSV] [--epochs N]
//                      [--goal MSE] [--max-fail N] [--bayesian]
//   grasp_sim evaluate --model M --data FILE [--failures N]
//   grasp_sim render   --object box|cylinder|glass [--height H] [--length L] [--x X] [--z Z] [--yaw DEG]
//                      [--gripper] --out IMG.png
//   grasp_sim predict  --model M --image IMG.png
//   grasp_sim plot-mse --log CSV --out PNG [--title T]
//   grasp_sim plot-fit --model M --data FILE --out PNG [--title T]
// The robot's view (docs/grasp.md, "the robot's view"):
//   grasp_sim robot-view    --out VIEW.yaml [--urdf URDF] [--posture W,S,E,N] [--table TOP_Z,X,Y,YAW]
//                           [--calibration CAMERA.yaml] [--size WxH]
//   grasp_sim robot-dataset --view VIEW.yaml --set SET --out FILE [--seed N] [--per-object N]
//                           [--snapshots DIR] [--urdf URDF]
//                           (SET: the thesis's sets; robot-mixed: Table 5's boxes at per-object
//                           random positions each, per-object cylinders and glasses; robot-shapes:
//                           49 x per-object boxes of random sizes at random positions)
//   grasp_sim robot-render  --view VIEW.yaml --object box|cylinder|glass [--height H] [--length L]
//                           [--x X] [--z Z] --out IMG.png
//   grasp_sim train ... --view VIEW.yaml   (targets x y z pitch in base_link; the view goes into the model)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "grasp_plots.h"
#include "servosila_engineer/grasp/datasets.h"
#include "servosila_engineer/grasp/mlp.h"
#include "servosila_engineer/grasp/renderer.h"
#include "servosila_engineer/grasp/robot_kinematics.h"
#include "servosila_engineer/grasp/robot_view.h"
#include "servosila_engineer/grasp/vision.h"

using namespace servosila_engineer::grasp;

namespace
{
void printError(const std::string& e)
{
  std::fprintf(stderr, "grasp_sim: %s\n", e.c_str());
}

// Prints the error; the exit status of a command that fails.
int fail(const std::string& e)
{
  printError(e);
  return 1;
}

int usage(const char* why)
{
  if (why)
    printError(why);
  std::fprintf(
      stderr,
      "usage:\n"
      "  grasp_sim dataset  --set train|test1|test2|test3|mixed|positions --out FILE [--seed N] [--per-object N]\n"
      "                     [--snapshots DIR] [--gripper]\n"
      "  grasp_sim train    --data FILE --model OUT [--seed N] [--log CSV] [--epochs N]\n"
      "                     [--goal MSE] [--max-fail N] [--bayesian]\n"
      "  grasp_sim evaluate --model M --data FILE [--failures N]\n"
      "  grasp_sim render   --object box|cylinder|glass [--height H] [--length L] [--x X] [--z Z]\n"
      "                     [--yaw DEG] [--gripper] --out IMG.png\n"
      "  grasp_sim predict  --model M --image IMG.png\n"
      "  grasp_sim plot-mse --log CSV --out PNG [--title T]\n"
      "  grasp_sim plot-fit --model M --data FILE --out PNG [--title T]\n"
      "  grasp_sim robot-view    --out VIEW.yaml [--urdf URDF] [--posture W,S,E,N] [--table TOP_Z,X,Y,YAW]\n"
      "                          [--calibration CAMERA.yaml] [--size WxH]\n"
      "  grasp_sim robot-dataset --view VIEW.yaml --set SET --out FILE [--seed N] [--per-object N]\n"
      "                          [--snapshots DIR] [--urdf URDF]   (SET: train, test1, test2, test3, mixed,\n"
      "                          positions, robot-mixed, robot-shapes)\n"
      "  grasp_sim robot-render  --view VIEW.yaml --object box|cylinder|glass [--height H] [--length L]\n"
      "                          [--x X] [--z Z] --out IMG.png\n"
      "  grasp_sim train ... --view VIEW.yaml: targets x y z pitch in base_link, the view in the model\n");
  return 2;
}

struct Args
{
  std::map<std::string, std::string> values;
  std::map<std::string, bool> flags;
  std::string error;
  bool has(const std::string& k) const { return values.count(k) > 0; }
  std::string get(const std::string& k, const std::string& d = "") const
  {
    const auto it = values.find(k);
    return it == values.end() ? d : it->second;
  }
  double number(const std::string& k, double d)
  {
    if (!has(k))
      return d;
    char* end = nullptr;
    const std::string v = get(k);
    const double x = std::strtod(v.c_str(), &end);
    if (end == v.c_str() || *end != '\0' || !std::isfinite(x))
      error = "--" + k + " needs a number, not '" + v + "'";
    return x;
  }
};

Args parse(int argc, char** argv, const std::vector<std::string>& flags)
{
  Args a;
  for (int i = 2; i < argc; ++i)
  {
    std::string k = argv[i];
    if (k.rfind("--", 0) != 0)
    {
      a.error = "unexpected '" + k + "'";
      break;
    }
    k = k.substr(2);
    bool is_flag = false;
    for (const auto& f : flags)
      is_flag = is_flag || f == k;
    if (is_flag)
    {
      a.flags[k] = true;
      continue;
    }
    if (i + 1 >= argc)
    {
      a.error = "--" + k + " needs a value";
      break;
    }
    a.values[k] = argv[++i];
  }
  return a;
}

void progress(std::size_t done, std::size_t total, double seconds)
{
  const int width = 30;
  const int fill = total ? static_cast<int>(width * done / total) : width;
  std::fprintf(stderr, "\r[%s%s] %zu/%zu  %.0f samples/s ", std::string(static_cast<std::size_t>(fill), '#').c_str(),
               std::string(static_cast<std::size_t>(width - fill), ' ').c_str(), done, total,
               seconds > 0 ? static_cast<double>(done) / seconds : 0.0);
  if (done == total)
    std::fprintf(stderr, "\n");
}

bool savePng(const std::string& path, const RgbaFrame& f)
{
  cv::Mat m(f.height, f.width, CV_8UC4, const_cast<std::uint8_t*>(f.data), f.stride);
  cv::Mat bgr;
  cv::cvtColor(m, bgr, cv::COLOR_RGBA2BGR);
  return cv::imwrite(path, bgr);
}

bool savePng(const std::string& path, const std::vector<std::uint8_t>& rgb, int w, int h)
{
  cv::Mat m(h, w, CV_8UC3, const_cast<std::uint8_t*>(rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(m, bgr, cv::COLOR_RGB2BGR);
  return cv::imwrite(path, bgr);
}

// --seed and --per-object, as the dataset commands take them; false (a.error) unless
// both are numbers.
bool readSetOptions(Args& a, std::uint64_t* seed, int* per_object)
{
  *seed = static_cast<std::uint64_t>(a.number("seed", 1));
  *per_object = static_cast<int>(a.number("per-object", 5));
  return a.error.empty();
}

double secondsSince(std::chrono::steady_clock::time_point t0)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void saveSnapshot(const std::string& dir, std::size_t i, const RgbaFrame& frame)
{
  char name[64];
  std::snprintf(name, sizeof name, "/%05zu.png", i);
  savePng(dir + name, frame);
}

// Sample i has no region: where it is, the thesis's scene's object x z or, in the
// robot's view, the grasp's x y.
void reportNoRegion(std::size_t i, const SceneObject& o, const GripperPose& truth, bool robot_view,
                    const std::string& why)
{
  const double x = robot_view ? truth.x : o.x, other = robot_view ? truth.y : o.z;
  std::fprintf(stderr, "\ngrasp_sim: sample %zu (%s h %.3f l %.3f at x %.3f %s %.3f): %s\n", i, objectName(o.type),
               o.height, o.length, x, robot_view ? "y" : "z", other, why.c_str());
}

// What a dataset command's loop over its objects gathers.
struct RenderedSet
{
  std::vector<DataRow> rows;        // a row for each object with a region
  std::vector<GripperPose> truths;  // every object's ground-truth grasp
  std::size_t missing = 0;          // the objects without a region
  double seconds = 0;               // the loop's time
};

// Renders every object (render(o, truth_of(o), &frame): "" or the error), keeps its
// region's descriptors with its grasp (a line on stderr for one without a region),
// saves the frame into snapshots (unless empty) and shows the progress. false (the
// error printed) if a render fails.
template <typename TruthOf, typename Render>
bool renderSet(const std::vector<SceneObject>& objects, TruthOf truth_of, Render render, bool robot_view,
               const SegmentParams& seg, const std::string& snapshots, RenderedSet* out)
{
  RegionFinder finder(seg);
  const auto t0 = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < objects.size(); ++i)
  {
    const SceneObject& o = objects[i];
    const GripperPose truth = truth_of(o);
    out->truths.push_back(truth);
    RgbaFrame frame;
    const std::string e = render(o, truth, &frame);
    if (!e.empty())
    {
      std::fprintf(stderr, "\ngrasp_sim: %s\n", e.c_str());
      return false;
    }
    Descriptors d;
    std::string why;
    if (!finder.describe(frame.data, frame.width, frame.height, frame.stride, &d, &why, 4))
    {
      ++out->missing;
      reportNoRegion(i, o, truth, robot_view, why);
    }
    else
    {
      out->rows.push_back(DataRow{d.features(), truth});
    }
    if (!snapshots.empty())
      saveSnapshot(snapshots, i, frame);
    const double s = secondsSince(t0);
    if (i + 1 == objects.size() || i % 25 == 0)
      progress(i + 1, objects.size(), s);
  }
  out->seconds = secondsSince(t0);
  return true;
}

int dataset(Args& a)
{
  if (!a.has("set") || !a.has("out"))
    return usage("dataset needs --set and --out");
  std::uint64_t seed = 0;
  int per_object = 0;
  if (!readSetOptions(a, &seed, &per_object))
    return usage(a.error.c_str());
  std::vector<SceneObject> objects;
  std::string e;
  if (!datasetObjects(a.get("set"), seed, per_object, &objects, &e))
    return usage(e.c_str());
  SceneRenderer r;
  if (!r.ok())
    return fail(r.error());
  const bool with_gripper = a.flags["gripper"];
  const auto render = [&](const SceneObject& o, const GripperPose& truth, RgbaFrame* frame)
  { return r.renderRgba(o, with_gripper ? &truth : nullptr, frame); };
  RenderedSet set;
  if (!renderSet(objects, groundTruthGrasp, render, false, SegmentParams(), a.get("snapshots"), &set))
    return 1;
  e = writeDataFile(a.get("out"), set.rows,
                    "grasp_sim dataset --set " + a.get("set") + " --seed " + std::to_string(seed) + " --per-object " +
                        std::to_string(per_object) + (with_gripper ? " --gripper" : ""));
  if (!e.empty())
    return fail(e);
  std::printf("%s: %zu samples of %zu objects (%zu without a region) in %.2f s, %.0f samples/s\n", a.get("out").c_str(),
              set.rows.size(), objects.size(), set.missing, set.seconds,
              static_cast<double>(objects.size()) / set.seconds);
  return 0;
}

bool readTrainOptions(Args& a, TrainOptions* o)
{
  o->seed = static_cast<std::uint64_t>(a.number("seed", 1));
  o->epochs = static_cast<int>(a.number("epochs", 1000));
  o->goal = a.number("goal", 5e-7);
  o->max_fail = static_cast<int>(a.number("max-fail", 6));
  o->bayesian = a.flags["bayesian"];
  return a.error.empty();
}

// The model is for the robot's view in the file at path: targets x y z pitch in its frame.
std::string trainForRobotView(const std::string& path, Model* model)
{
  std::string e = loadRobotView(path, &model->robot_view);
  if (!e.empty())
    return e;
  model->has_robot_view = true;
  model->frame = model->robot_view.frame;
  model->outputs = {"x", "y", "z", "pitch"};
  return std::string();
}

void printTrainingHeader(std::size_t samples, const Model& model, const TrainOptions& o)
{
  std::printf("training 7-15-10-4 on %zu samples, targets %s %s %s %s in %s (%s, seed %llu)\n", samples,
              model.outputs[0].c_str(), model.outputs[1].c_str(), model.outputs[2].c_str(), model.outputs[3].c_str(),
              model.frame.c_str(),
              o.bayesian ? "trainbr: Bayesian regularisation, every sample trains" : "trainlm, split 70/15/15",
              static_cast<unsigned long long>(o.seed));
  std::printf("%6s %12s %12s %10s %10s %8s\n", "epoch", "train MSE", "val MSE", "mu", "gradient", "ms");
}

// An epoch into the log (if any), and every tenth on stdout.
void recordEpoch(FILE* log, const EpochRecord& h, bool bayesian)
{
  if (log)
    std::fprintf(log, "%d,%.9g,%.9g,%.9g,%.3g,%.6g,%.6f\n", h.epoch, h.train_mse, h.val_mse, h.test_mse, h.mu,
                 h.gradient, h.seconds);
  if (h.epoch % 10 == 0)
    std::printf("%6d %12.4e %12.4e %10.1e %10.3e %8.2f%s\n", h.epoch, h.train_mse, h.val_mse, h.mu, h.gradient,
                1e3 * h.seconds, bayesian ? ("  gamma " + std::to_string(h.effective_params)).c_str() : "");
}

// The figure the returned network is known by.
struct ReturnedFigure
{
  const char* which;
  double value;
};

ReturnedFigure returnedFigure(const TrainResult& r)
{
  // Without a validation set (too few samples) the returned network's figure is its
  // training MSE.
  const bool have_val = !std::isnan(r.returned_val_mse);
  const char* which = have_val ? "best validation MSE" : "training MSE (no validation set)";
  const double returned = have_val ? r.returned_val_mse : r.returned_train_mse;
  return {which, returned};
}

void printTrainingStop(const TrainResult& r, bool bayesian)
{
  double total = 0;
  for (const auto& h : r.history)
    total += h.seconds;
  if (bayesian)
    std::printf("stopped after %zu epochs: %s; training MSE %.4e, %.1f effective parameters; %.2f ms per epoch\n",
                r.history.size() - 1, r.stop_reason.c_str(), r.history.back().train_mse,
                r.history.back().effective_params, 1e3 * total / static_cast<double>(r.history.size()));
  const ReturnedFigure f = returnedFigure(r);
  if (!bayesian)
    std::printf("stopped after %zu epochs: %s; %s %.4e at epoch %d; %.2f ms per epoch\n", r.history.size() - 1,
                r.stop_reason.c_str(), f.which, f.value, r.best_epoch,
                1e3 * total / static_cast<double>(r.history.size()));
}

// What the model file says of its training.
std::string trainingProvenance(const Args& a, const TrainOptions& o, const TrainResult& r)
{
  const ReturnedFigure f = returnedFigure(r);
  return "grasp_sim train --data " + a.get("data") + " --seed " + std::to_string(o.seed) +
         (a.has("view") ? " --view " + a.get("view") : std::string()) +
         (o.bayesian ? " --bayesian: " + std::to_string(r.history.size() - 1) + " epochs, " + r.stop_reason
                     : ": " + std::string(f.which) + " " + std::to_string(f.value) + " at epoch " +
                           std::to_string(r.best_epoch));
}

int train(Args& a)
{
  if (!a.has("data") || !a.has("model"))
    return usage("train needs --data and --model");
  TrainOptions o;
  if (!readTrainOptions(a, &o))
    return usage(a.error.c_str());
  std::vector<DataRow> rows;
  std::string e = readDataFile(a.get("data"), &rows);
  if (!e.empty())
    return fail(e);
  Model model;
  if (a.has("view"))
  {
    e = trainForRobotView(a.get("view"), &model);
    if (!e.empty())
      return fail(e);
  }
  Eigen::MatrixXd x, t;
  e = toMatrices(rows, model.outputs, &x, &t);
  if (!e.empty())
    return usage(e.c_str());
  FILE* log = a.has("log") ? std::fopen(a.get("log").c_str(), "w") : nullptr;
  if (a.has("log") && !log)
    return fail(a.get("log") + ": cannot write");
  if (log)
    std::fprintf(log, "epoch,train_mse,val_mse,test_mse,mu,gradient,seconds\n");
  printTrainingHeader(rows.size(), model, o);
  const TrainResult r =
      trainLevenbergMarquardt(x, t, o, &model, [&](const EpochRecord& h) { recordEpoch(log, h, o.bayesian); });
  if (log)
    std::fclose(log);
  printTrainingStop(r, o.bayesian);
  e = saveModel(model, a.get("model"), trainingProvenance(a, o, r));
  if (!e.empty())
    return fail(e);
  std::printf("model: %s\n", a.get("model").c_str());
  return 0;
}

// The model's outputs (y) for a data file's samples, with their targets (t).
bool predictData(Args& a, Eigen::MatrixXd* t, Eigen::MatrixXd* y, std::vector<std::string>* outputs = nullptr)
{
  Model model;
  std::string e = loadModel(a.get("model"), &model);
  std::vector<DataRow> rows;
  if (e.empty())
    e = readDataFile(a.get("data"), &rows);
  if (!e.empty())
  {
    printError(e);
    return false;
  }
  Eigen::MatrixXd x;
  e = toMatrices(rows, model.outputs, &x, t);
  if (!e.empty())
  {
    printError(a.get("model") + ": " + e);
    return false;
  }
  *y = model.predict(x);
  if (outputs)
    *outputs = model.outputs;
  return true;
}

int evaluate(Args& a)
{
  if (!a.has("data") || !a.has("model"))
    return usage("evaluate needs --model and --data");
  Eigen::MatrixXd t, y;
  std::vector<std::string> outputs;
  if (!predictData(a, &t, &y, &outputs))
    return 1;
  const Eigen::MatrixXd err = (y - t).cwiseAbs();
  // Success: |error| < 0.01 m on positions, < 4 degrees on the angle (the thesis's roll,
  // or the robot view's approach pitch).
  const auto isAngle = [&](Eigen::Index k)
  {
    const std::string& n = outputs[static_cast<std::size_t>(k)];
    return n == "roll" || n == "pitch" || n == "yaw";
  };
  const auto success = [&](Eigen::Index s)
  {
    for (Eigen::Index k = 0; k < err.rows(); ++k)
      if (!(err(k, s) < (isAngle(k) ? 4.0 : 0.01)))
        return false;
    return true;
  };
  int ok = 0;
  for (Eigen::Index s = 0; s < err.cols(); ++s)
    ok += success(s);
  std::printf("%s: %d of %lld grasps succeed (%.1f %%): |error| < 0.01 m on x, y, z and < 4 deg on %s\n",
              a.get("data").c_str(), ok, static_cast<long long>(err.cols()), 100.0 * ok / err.cols(),
              outputs.back().c_str());
  std::printf("%-11s %10s %10s %10s\n", "", "mean |e|", "max |e|", "rms");
  for (Eigen::Index k = 0; k < err.rows(); ++k)
  {
    const std::string name = outputs[static_cast<std::size_t>(k)] + (isAngle(k) ? " (deg)" : " (m)");
    std::printf("%-11s %10.4f %10.4f %10.4f\n", name.c_str(), err.row(k).mean(), err.row(k).maxCoeff(),
                std::sqrt(err.row(k).squaredNorm() / err.cols()));
  }
  if (outputs.back() == "roll")
    std::printf(
        "thesis: every box of test parts 1 and 2 grasped (100 %%); the cylinders and glasses of part 3 "
        "failed\n");
  const int show = static_cast<int>(a.number("failures", 0));
  if (!a.error.empty())
    return usage(a.error.c_str());
  int shown = 0;
  for (Eigen::Index s = 0; s < err.cols() && shown < show; ++s)
  {
    if (success(s))
      continue;
    if (shown++ == 0)
      std::printf("failed grasps (sample: target x y z %s -> output):\n", outputs.back().c_str());
    std::printf("  %4lld: %7.4f %7.4f %7.4f %7.2f -> %7.4f %7.4f %7.4f %7.2f\n", static_cast<long long>(s + 1), t(0, s),
                t(1, s), t(2, s), t(3, s), y(0, s), y(1, s), y(2, s), y(3, s));
  }
  return 0;
}

bool sceneFromArgs(Args& a, SceneObject* o)
{
  if (!parseObjectType(a.get("object", "box"), &o->type))
  {
    a.error = "--object is box, cylinder or glass";
    return false;
  }
  o->height = a.number("height", 0.05);
  o->length = a.number("length", 0.05);
  o->x = a.number("x", 0.49);
  o->z = a.number("z", 0.5);
  o->yaw = a.number("yaw", 0.0);
  return a.error.empty();
}

int render(Args& a)
{
  SceneObject o;
  if (!sceneFromArgs(a, &o) || !a.has("out"))
    return usage(a.error.empty() ? "render needs --out" : a.error.c_str());
  SceneRenderer r;
  std::vector<std::uint8_t> rgb;
  const GripperPose g = groundTruthGrasp(o);
  const std::string e = r.ok() ? r.render(o, a.flags["gripper"] ? &g : nullptr, &rgb) : r.error();
  if (!e.empty() || !savePng(a.get("out"), rgb, r.width(), r.height()))
    return fail(e.empty() ? "cannot write " + a.get("out") : e);
  std::printf("%s: %s h %.3f l %.3f at x %.3f z %.3f yaw %.1f; grasp x %.4f y %.4f z %.4f roll %.1f\n",
              a.get("out").c_str(), objectName(o.type), o.height, o.length, o.x, o.z, o.yaw, g.x, g.y, g.z, g.roll);
  return 0;
}

int predict(Args& a)
{
  if (!a.has("model") || !a.has("image"))
    return usage("predict needs --model and --image");
  Model model;
  std::string e = loadModel(a.get("model"), &model);
  if (!e.empty())
    return fail(e);
  cv::Mat bgr = cv::imread(a.get("image"), cv::IMREAD_COLOR);
  if (bgr.empty())
    return fail(a.get("image") + ": cannot read the image");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  Descriptors d;
  std::string why;
  if (!describeLargestRegion(rgb.data, rgb.cols, rgb.rows, rgb.step, SegmentParams(), &d, &why))
  {
    std::printf("{\"error\": \"%s\"}\n", why.c_str());
    return 1;
  }
  const auto f = d.features();
  Eigen::VectorXd in(7);
  for (int k = 0; k < 7; ++k)
    in(k) = f[static_cast<std::size_t>(k)];
  const Eigen::VectorXd out = model.predict(in);
  std::printf(
      "{\"x\": %.6f, \"y\": %.6f, \"z\": %.6f, \"roll\": %.3f, \"descriptors\": {\"centroid_x\": %.4f, "
      "\"centroid_y\": %.4f, \"orientation\": %.4f, \"major_axis\": %.4f, \"minor_axis\": %.4f, "
      "\"axis_ratio\": %.6f, \"eccentricity\": %.6f, \"area\": %zu}}\n",
      out(0), out(1), out(2), out(3), f[0], f[1], f[2], f[3], f[4], f[5], f[6], d.area);
  return 0;
}

int plotMse(Args& a)
{
  if (!a.has("log") || !a.has("out"))
    return usage("plot-mse needs --log and --out");
  FILE* f = std::fopen(a.get("log").c_str(), "r");
  if (!f)
    return fail(a.get("log") + ": cannot read");
  Series train{"train", {}, {}, 200, 80, 0}, val{"validation", {}, {}, 0, 150, 0}, test{"test", {}, {}, 0, 0, 200};
  char line[512];
  if (!std::fgets(line, sizeof line, f))
    line[0] = '\0';  // the header
  while (std::fgets(line, sizeof line, f))
  {
    double e, tr, va, te, mu, g, sec;
    if (std::sscanf(line, "%lf,%lf,%lf,%lf,%lf,%lf,%lf", &e, &tr, &va, &te, &mu, &g, &sec) != 7)
      continue;
    for (Series* s : {&train, &val, &test})
      s->x.push_back(e);
    train.y.push_back(tr);
    val.y.push_back(va);
    test.y.push_back(te);
  }
  std::fclose(f);
  const std::string e = plotLogLines(a.get("out"), a.get("title", "Mean squared error per epoch (normalised targets)"),
                                     "epoch", "MSE", {train, val, test}, 5e-7, "goal 5e-7");
  if (!e.empty())
    return fail(e);
  std::printf("%s: %zu epochs\n", a.get("out").c_str(), train.x.size());
  return 0;
}

int plotFit(Args& a)
{
  if (!a.has("model") || !a.has("data") || !a.has("out"))
    return usage("plot-fit needs --model, --data and --out");
  Eigen::MatrixXd t, y;
  std::vector<std::string> outputs;
  if (!predictData(a, &t, &y, &outputs) || outputs.size() != 4)
    return 1;
  std::vector<Series> panels = {{"x (m)", {}, {}, 200, 80, 0},
                                {"y (m)", {}, {}, 0, 150, 0},
                                {"z (m)", {}, {}, 0, 0, 200},
                                {outputs[3] + " (deg)", {}, {}, 150, 0, 150}};
  for (Eigen::Index s = 0; s < t.cols(); ++s)
    for (int k = 0; k < 4; ++k)
    {
      panels[static_cast<std::size_t>(k)].x.push_back(t(k, s));
      panels[static_cast<std::size_t>(k)].y.push_back(y(k, s));
    }
  const std::string e =
      plotScatterPanels(a.get("out"), a.get("title", "Network output against target: " + a.get("data")), panels);
  if (!e.empty())
    return fail(e);
  std::printf("%s: %lld samples\n", a.get("out").c_str(), static_cast<long long>(t.cols()));
  return 0;
}

// --- the robot's view --------------------------------------------------------------

#ifndef SERVOSILA_SOURCE_DIR
#define SERVOSILA_SOURCE_DIR "."
#endif

std::string urdfPath(const Args& a)
{
  return a.get("urdf", std::string(SERVOSILA_SOURCE_DIR) + "/urdf/servosila_engineer.urdf");
}

// "a,b,c" -> numbers; false unless exactly n finite ones.
bool numberList(const std::string& text, std::size_t n, std::vector<double>* out)
{
  out->clear();
  std::size_t start = 0;
  while (start <= text.size())
  {
    const std::size_t end = std::min(text.find(',', start), text.size());
    const std::string item = text.substr(start, end - start);
    char* stop = nullptr;
    const double v = std::strtod(item.c_str(), &stop);
    if (item.empty() || *stop != '\0' || !std::isfinite(v))
      return false;
    out->push_back(v);
    start = end + 1;
  }
  return out->size() == n;
}

void printRobotView(const RobotView& v)
{
  const auto axis = v.camera_pose.axis(2);
  std::printf("posture (rad):");
  for (std::size_t i = 0; i < v.posture.joints.size(); ++i)
    std::printf(" %s %.4f", v.posture.joints[i].c_str(), v.posture.positions[i]);
  std::printf("\ncamera %s in %s: at (%.4f, %.4f, %.4f) m, optical axis (%.4f, %.4f, %.4f), pitch %.2f deg\n",
              v.camera_frame.c_str(), v.frame.c_str(), v.camera_pose.t[0], v.camera_pose.t[1], v.camera_pose.t[2],
              axis[0], axis[1], axis[2], std::asin(axis[2]) * 180.0 / M_PI);
  std::printf("intrinsics (%s): %dx%d fx %.3f fy %.3f cx %.3f cy %.3f; min_area %zu px\n", v.intrinsics_source.c_str(),
              v.intrinsics.width, v.intrinsics.height, v.intrinsics.fx, v.intrinsics.fy, v.intrinsics.cx,
              v.intrinsics.cy, v.min_area);
  std::printf("table: top z %.3f, centre (%.3f, %.3f), yaw %.3f rad, %.2f x %.2f m; object area %.2f x %.2f m\n",
              v.table.top_z, v.table.x, v.table.y, v.table.yaw, v.table.depth, v.table.width, v.table.area_depth,
              v.table.area_width);
}

// Whether the largest objects stay inside the w x h image, and where they land (printed).
bool largestObjectsInside(const RobotView& v, int w, int h)
{
  // Where the largest objects' corners land: the longest box (0.2 m) and the tallest
  // (0.2 m) at the area's corners.
  double u0 = 1e9, u1 = -1e9, v0 = 1e9, v1 = -1e9;
  const double c = std::cos(v.table.yaw), s = std::sin(v.table.yaw);
  for (int i = 0; i < 16; ++i)
  {
    const double tx = (i & 1 ? 1 : -1) * (v.table.area_depth / 2 + 0.1);
    const double ty = (i & 2 ? 1 : -1) * (v.table.area_width / 2 + SceneObject::kBoxWidth);
    const double z = v.table.top_z + (i & 4 ? 0.2 : 0.0);
    double pu = 0, pv = 0;
    if (!projectToImage(v, {v.table.x + c * tx - s * ty, v.table.y + s * tx + c * ty, z}, &pu, &pv))
      pu = pv = -1e9;
    u0 = std::min(u0, pu);
    u1 = std::max(u1, pu);
    v0 = std::min(v0, pv);
    v1 = std::max(v1, pv);
  }
  const bool inside = u0 >= 0 && v0 >= 0 && u1 <= w - 1 && v1 <= h - 1;
  std::printf("the largest objects span u %.1f .. %.1f, v %.1f .. %.1f px of %dx%d: %s\n", u0, u1, v0, v1, w, h,
              inside ? "inside the image" : "NOT inside the image");
  return inside;
}

int robotViewCommand(Args& a)
{
  if (!a.has("out"))
    return usage("robot-view needs --out");
  RobotView v = defaultRobotView();
  std::vector<double> nums;
  if (a.has("posture"))
  {
    if (!numberList(a.get("posture"), 4, &nums))
      return usage("--posture needs 4 angles (rad): waist,shoulder,elbow,neck");
    v.posture.positions = nums;
  }
  if (a.has("table"))
  {
    if (!numberList(a.get("table"), 4, &nums))
      return usage("--table needs top_z,x,y,yaw (m, m, m, rad)");
    v.table.top_z = nums[0];
    v.table.x = nums[1];
    v.table.y = nums[2];
    v.table.yaw = nums[3];
  }
  CameraIntrinsics native = defaultFrontZoomIntrinsics();
  std::string e;
  if (a.has("calibration"))
  {
    e = loadCalibrationIntrinsics(a.get("calibration"), &native);
    if (!e.empty())
      return fail(e);
    v.intrinsics_source = a.get("calibration");
  }
  int w = 640, h = 360;
  if (a.has("size") && std::sscanf(a.get("size").c_str(), "%dx%d", &w, &h) != 2)
    return usage("--size is WxH");
  v.intrinsics = native.scaled(w, h);
  // The thesis kept regions over 500 px of a 900 x 600 image: the same share of the image.
  v.min_area = static_cast<std::size_t>(std::lround(500.0 * w * h / (900.0 * 600.0)));
  std::string urdf;
  e = readTextFile(urdfPath(a), &urdf);
  if (e.empty())
    e = cameraPoseFromUrdf(urdf, &v);
  if (e.empty())
    e = checkRobotView(v);
  if (!e.empty())
    return fail(e);
  printRobotView(v);
  const bool inside = largestObjectsInside(v, w, h);
  e = saveRobotView(v, a.get("out"));
  if (!e.empty())
    return fail(e);
  std::printf("view: %s\n", a.get("out").c_str());
  return inside ? 0 : 1;
}

// Checks that every grasp is reachable with margin (rad) on every joint and prints how
// it went. false (the error printed) if the inverse kinematics fails.
bool checkAndPrintReach(const std::string& urdf, const std::vector<GripperPose>& truths, double margin,
                        ReachReport* reach)
{
  const std::string e = checkReachable(urdf, truths, margin, reach);
  if (!e.empty())
  {
    printError("inverse kinematics: " + e);
    return false;
  }
  std::printf("reachable: %zu of %zu grasps with every joint %.4f rad (%.1f deg) inside its limits", reach->reachable,
              reach->checked, margin, margin * 180.0 / M_PI);
  if (reach->reachable > 0)
    std::printf("; closest to a limit: %s at %.4f rad (%.1f deg) from it (sample %zu)", reach->min_joint.c_str(),
                reach->min_limit_distance, reach->min_limit_distance * 180.0 / M_PI, reach->min_index);
  std::printf("\n");
  for (const auto& f : reach->failures)
    std::printf("  not reachable: %s\n", f.c_str());
  return true;
}

std::size_t countTopGrasps(const std::vector<DataRow>& rows)
{
  std::size_t top = 0;
  for (const DataRow& row : rows)
    top += isTopGrasp(row.pose);
  return top;
}

int robotDataset(Args& a)
{
  if (!a.has("view") || !a.has("set") || !a.has("out"))
    return usage("robot-dataset needs --view, --set and --out");
  std::uint64_t seed = 0;
  int per_object = 0;
  if (!readSetOptions(a, &seed, &per_object))
    return usage(a.error.c_str());
  RobotView view;
  std::string e = loadRobotView(a.get("view"), &view);
  std::string urdf;
  if (e.empty())
    e = readTextFile(urdfPath(a), &urdf);
  if (!e.empty())
    return fail(e);
  std::vector<SceneObject> objects;
  if (!robotDatasetObjects(a.get("set"), seed, per_object, &objects, &e))
    return usage(e.c_str());
  RobotSceneRenderer r(view);
  if (!r.ok())
    return fail(r.error());
  SegmentParams seg;
  seg.min_area = view.min_area;
  const auto truth_of = [&](const SceneObject& o) { return robotGroundTruth(o, view.table); };
  const auto render = [&](const SceneObject& o, const GripperPose&, RgbaFrame* frame) { return r.render(o, frame); };
  RenderedSet set;
  if (!renderSet(objects, truth_of, render, true, seg, a.get("snapshots"), &set))
    return 1;
  // Every ground-truth grasp must be reachable with a 5 degree margin on every joint.
  const double margin = a.number("margin", 0.0873);
  ReachReport reach;
  if (!checkAndPrintReach(urdf, set.truths, margin, &reach))
    return 1;
  e = writeDataFile(a.get("out"), set.rows,
                    "grasp_sim robot-dataset --view " + a.get("view") + " --set " + a.get("set") + " --seed " +
                        std::to_string(seed) + " --per-object " + std::to_string(per_object) + " (frame " + view.frame +
                        ", roll 0, yaw and pitch in degrees)");
  if (!e.empty())
    return fail(e);
  const std::size_t top = countTopGrasps(set.rows);
  std::printf(
      "%s: %zu samples of %zu objects (%zu without a region; %zu top, %zu side grasps) in %.2f s, %.0f samples/s\n",
      a.get("out").c_str(), set.rows.size(), objects.size(), set.missing, top, set.rows.size() - top, set.seconds,
      static_cast<double>(objects.size()) / set.seconds);
  return reach.reachable == reach.checked && set.missing == 0 ? 0 : 1;
}

int robotRender(Args& a)
{
  SceneObject o;
  if (!a.has("view") || !sceneFromArgs(a, &o) || !a.has("out"))
    return usage(a.error.empty() ? "robot-render needs --view and --out" : a.error.c_str());
  RobotView view;
  std::string e = loadRobotView(a.get("view"), &view);
  if (!e.empty())
    return fail(e);
  RobotSceneRenderer r(view);
  RgbaFrame f;
  e = r.ok() ? r.render(o, &f) : r.error();
  if (!e.empty() || !savePng(a.get("out"), f))
    return fail(e.empty() ? "cannot write " + a.get("out") : e);
  const GripperPose g = robotGroundTruth(o, view.table);
  Descriptors d;
  SegmentParams seg;
  seg.min_area = view.min_area;
  RegionFinder finder(seg);
  const bool found = finder.describe(f.data, f.width, f.height, f.stride, &d, nullptr, 4);
  std::printf("%s: %s h %.3f l %.3f; grasp in %s x %.4f y %.4f z %.4f pitch %.0f; region %zu px%s\n",
              a.get("out").c_str(), objectName(o.type), o.height, o.length, view.frame.c_str(), g.x, g.y, g.z, g.pitch,
              found ? d.area : 0, found ? "" : " (none over min_area)");
  return 0;
}

}  // namespace

int main(int argc, char** argv)
{
  if (argc < 2)
    return usage(nullptr);
  const std::string cmd = argv[1];
  Args a = parse(argc, argv, {"gripper", "bayesian"});
  if (!a.error.empty())
    return usage(a.error.c_str());
  const std::pair<const char*, int (*)(Args&)> commands[] = {{"dataset", dataset},
                                                             {"train", train},
                                                             {"evaluate", evaluate},
                                                             {"render", render},
                                                             {"predict", predict},
                                                             {"plot-mse", plotMse},
                                                             {"plot-fit", plotFit},
                                                             {"robot-view", robotViewCommand},
                                                             {"robot-dataset", robotDataset},
                                                             {"robot-render", robotRender}};
  for (const auto& c : commands)
    if (cmd == c.first)
      return c.second(a);
  return usage(("unknown command '" + cmd + "'").c_str());
}
