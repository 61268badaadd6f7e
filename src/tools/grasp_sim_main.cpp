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
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "grasp_plots.h"
#include "servosila_engineer/grasp/datasets.h"
#include "servosila_engineer/grasp/mlp.h"
#include "servosila_engineer/grasp/renderer.h"
#include "servosila_engineer/grasp/vision.h"

using namespace servosila_engineer::grasp;

namespace
{
int usage(const char* why)
{
  if (why)
    std::fprintf(stderr, "grasp_sim: %s\n", why);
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
      "  grasp_sim plot-fit --model M --data FILE --out PNG [--title T]\n");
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

int dataset(Args& a)
{
  if (!a.has("set") || !a.has("out"))
    return usage("dataset needs --set and --out");
  const auto seed = static_cast<std::uint64_t>(a.number("seed", 1));
  const int per_object = static_cast<int>(a.number("per-object", 5));
  if (!a.error.empty())
    return usage(a.error.c_str());
  std::vector<SceneObject> objects;
  std::string e;
  if (!datasetObjects(a.get("set"), seed, per_object, &objects, &e))
    return usage(e.c_str());
  SceneRenderer r;
  if (!r.ok())
  {
    std::fprintf(stderr, "grasp_sim: %s\n", r.error().c_str());
    return 1;
  }
  const bool with_gripper = a.flags["gripper"];
  const std::string snapshots = a.get("snapshots");
  std::vector<DataRow> rows;
  std::vector<std::uint8_t> rgb;
  RegionFinder finder;
  std::size_t missing = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < objects.size(); ++i)
  {
    const SceneObject& o = objects[i];
    const GripperPose truth = groundTruthGrasp(o);
    RgbaFrame frame;
    e = r.renderRgba(o, with_gripper ? &truth : nullptr, &frame);
    if (!e.empty())
    {
      std::fprintf(stderr, "\ngrasp_sim: %s\n", e.c_str());
      return 1;
    }
    Descriptors d;
    std::string why;
    if (!finder.describe(frame.data, frame.width, frame.height, frame.stride, &d, &why, 4))
    {
      ++missing;
      std::fprintf(stderr, "\ngrasp_sim: sample %zu (%s h %.3f l %.3f at x %.3f z %.3f): %s\n", i, objectName(o.type),
                   o.height, o.length, o.x, o.z, why.c_str());
    }
    else
    {
      rows.push_back(DataRow{d.features(), truth});
    }
    if (!snapshots.empty())
    {
      char name[64];
      std::snprintf(name, sizeof name, "/%05zu.png", i);
      savePng(snapshots + name, frame);
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (i + 1 == objects.size() || i % 25 == 0)
      progress(i + 1, objects.size(), s);
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  e = writeDataFile(a.get("out"), rows,
                    "grasp_sim dataset --set " + a.get("set") + " --seed " + std::to_string(seed) + " --per-object " +
                        std::to_string(per_object) + (with_gripper ? " --gripper" : ""));
  if (!e.empty())
  {
    std::fprintf(stderr, "grasp_sim: %s\n", e.c_str());
    return 1;
  }
  std::printf("%s: %zu samples of %zu objects (%zu without a region) in %.2f s, %.0f samples/s\n", a.get("out").c_str(),
              rows.size(), objects.size(), missing, s, static_cast<double>(objects.size()) / s);
  return 0;
}

int train(Args& a)
{
  if (!a.has("data") || !a.has("model"))
    return usage("train needs --data and --model");
  TrainOptions o;
  o.seed = static_cast<std::uint64_t>(a.number("seed", 1));
  o.epochs = static_cast<int>(a.number("epochs", 1000));
  o.goal = a.number("goal", 5e-7);
  o.max_fail = static_cast<int>(a.number("max-fail", 6));
  o.bayesian = a.flags["bayesian"];
  if (!a.error.empty())
    return usage(a.error.c_str());
  std::vector<DataRow> rows;
  std::string e = readDataFile(a.get("data"), &rows);
  if (!e.empty())
  {
    std::fprintf(stderr, "grasp_sim: %s\n", e.c_str());
    return 1;
  }
  Eigen::MatrixXd x, t;
  toMatrices(rows, &x, &t);
  FILE* log = a.has("log") ? std::fopen(a.get("log").c_str(), "w") : nullptr;
  if (a.has("log") && !log)
  {
    std::fprintf(stderr, "grasp_sim: %s: cannot write\n", a.get("log").c_str());
    return 1;
  }
  if (log)
    std::fprintf(log, "epoch,train_mse,val_mse,test_mse,mu,gradient,seconds\n");
  Model model;
  std::printf("training 7-15-10-4 on %zu samples (%s, seed %llu)\n", rows.size(),
              o.bayesian ? "trainbr: Bayesian regularisation, every sample trains" : "trainlm, split 70/15/15",
              static_cast<unsigned long long>(o.seed));
  std::printf("%6s %12s %12s %10s %10s %8s\n", "epoch", "train MSE", "val MSE", "mu", "gradient", "ms");
  const TrainResult r = trainLevenbergMarquardt(
      x, t, o, &model,
      [&](const EpochRecord& h)
      {
        if (log)
          std::fprintf(log, "%d,%.9g,%.9g,%.9g,%.3g,%.6g,%.6f\n", h.epoch, h.train_mse, h.val_mse, h.test_mse, h.mu,
                       h.gradient, h.seconds);
        if (h.epoch % 10 == 0)
          std::printf("%6d %12.4e %12.4e %10.1e %10.3e %8.2f%s\n", h.epoch, h.train_mse, h.val_mse, h.mu, h.gradient,
                      1e3 * h.seconds, o.bayesian ? ("  gamma " + std::to_string(h.effective_params)).c_str() : "");
      });
  if (log)
    std::fclose(log);
  double total = 0;
  for (const auto& h : r.history)
    total += h.seconds;
  if (o.bayesian)
    std::printf("stopped after %zu epochs: %s; training MSE %.4e, %.1f effective parameters; %.2f ms per epoch\n",
                r.history.size() - 1, r.stop_reason.c_str(), r.history.back().train_mse,
                r.history.back().effective_params, 1e3 * total / static_cast<double>(r.history.size()));
  // Without a validation set (too few samples) the returned network's figure is its
  // training MSE.
  const bool have_val = !std::isnan(r.returned_val_mse);
  const char* which = have_val ? "best validation MSE" : "training MSE (no validation set)";
  const double returned = have_val ? r.returned_val_mse : r.returned_train_mse;
  if (!o.bayesian)
    std::printf("stopped after %zu epochs: %s; %s %.4e at epoch %d; %.2f ms per epoch\n", r.history.size() - 1,
                r.stop_reason.c_str(), which, returned, r.best_epoch,
                1e3 * total / static_cast<double>(r.history.size()));
  e = saveModel(model, a.get("model"),
                "grasp_sim train --data " + a.get("data") + " --seed " + std::to_string(o.seed) +
                    (o.bayesian ? " --bayesian: " + std::to_string(r.history.size() - 1) + " epochs, " + r.stop_reason
                                : ": " + std::string(which) + " " + std::to_string(returned) + " at epoch " +
                                      std::to_string(r.best_epoch)));
  if (!e.empty())
  {
    std::fprintf(stderr, "grasp_sim: %s\n", e.c_str());
    return 1;
  }
  std::printf("model: %s\n", a.get("model").c_str());
  return 0;
}

// The model's outputs (y) for a data file's samples, with their targets (t).
bool predictData(Args& a, Eigen::MatrixXd* t, Eigen::MatrixXd* y)
{
  Model model;
  std::string e = loadModel(a.get("model"), &model);
  std::vector<DataRow> rows;
  if (e.empty())
    e = readDataFile(a.get("data"), &rows);
  if (!e.empty())
  {
    std::fprintf(stderr, "grasp_sim: %s\n", e.c_str());
    return false;
  }
  Eigen::MatrixXd x;
  toMatrices(rows, &x, t);
  *y = model.predict(x);
  return true;
}

int evaluate(Args& a)
{
  if (!a.has("data") || !a.has("model"))
    return usage("evaluate needs --model and --data");
  Eigen::MatrixXd t, y;
  if (!predictData(a, &t, &y))
    return 1;
  const Eigen::MatrixXd err = (y - t).cwiseAbs();
  int ok = 0;
  for (Eigen::Index s = 0; s < err.cols(); ++s)
    ok += err(0, s) < 0.01 && err(1, s) < 0.01 && err(2, s) < 0.01 && err(3, s) < 4.0;
  const char* names[4] = {"x (m)", "y (m)", "z (m)", "roll (deg)"};
  std::printf("%s: %d of %lld grasps succeed (%.1f %%): |error| < 0.01 m on x, y, z and < 4 deg on roll\n",
              a.get("data").c_str(), ok, static_cast<long long>(err.cols()), 100.0 * ok / err.cols());
  std::printf("%-11s %10s %10s %10s\n", "", "mean |e|", "max |e|", "rms");
  for (int k = 0; k < 4; ++k)
    std::printf("%-11s %10.4f %10.4f %10.4f\n", names[k], err.row(k).mean(), err.row(k).maxCoeff(),
                std::sqrt(err.row(k).squaredNorm() / err.cols()));
  std::printf(
      "thesis: every box of test parts 1 and 2 grasped (100 %%); the cylinders and glasses of part 3 "
      "failed\n");
  const int show = static_cast<int>(a.number("failures", 0));
  if (!a.error.empty())
    return usage(a.error.c_str());
  int shown = 0;
  for (Eigen::Index s = 0; s < err.cols() && shown < show; ++s)
  {
    if (err(0, s) < 0.01 && err(1, s) < 0.01 && err(2, s) < 0.01 && err(3, s) < 4.0)
      continue;
    if (shown++ == 0)
      std::printf("failed grasps (sample: target x y z roll -> output):\n");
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
  {
    std::fprintf(stderr, "grasp_sim: %s\n", e.empty() ? ("cannot write " + a.get("out")).c_str() : e.c_str());
    return 1;
  }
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
  {
    std::fprintf(stderr, "grasp_sim: %s\n", e.c_str());
    return 1;
  }
  cv::Mat bgr = cv::imread(a.get("image"), cv::IMREAD_COLOR);
  if (bgr.empty())
  {
    std::fprintf(stderr, "grasp_sim: %s: cannot read the image\n", a.get("image").c_str());
    return 1;
  }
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
  {
    std::fprintf(stderr, "grasp_sim: %s: cannot read\n", a.get("log").c_str());
    return 1;
  }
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
  {
    std::fprintf(stderr, "grasp_sim: %s\n", e.c_str());
    return 1;
  }
  std::printf("%s: %zu epochs\n", a.get("out").c_str(), train.x.size());
  return 0;
}

int plotFit(Args& a)
{
  if (!a.has("model") || !a.has("data") || !a.has("out"))
    return usage("plot-fit needs --model, --data and --out");
  Eigen::MatrixXd t, y;
  if (!predictData(a, &t, &y))
    return 1;
  std::vector<Series> panels = {{"x (m)", {}, {}, 200, 80, 0},
                                {"y (m)", {}, {}, 0, 150, 0},
                                {"z (m)", {}, {}, 0, 0, 200},
                                {"roll (deg)", {}, {}, 150, 0, 150}};
  for (Eigen::Index s = 0; s < t.cols(); ++s)
    for (int k = 0; k < 4; ++k)
    {
      panels[static_cast<std::size_t>(k)].x.push_back(t(k, s));
      panels[static_cast<std::size_t>(k)].y.push_back(y(k, s));
    }
  const std::string e =
      plotScatterPanels(a.get("out"), a.get("title", "Network output against target: " + a.get("data")), panels);
  if (!e.empty())
  {
    std::fprintf(stderr, "grasp_sim: %s\n", e.c_str());
    return 1;
  }
  std::printf("%s: %lld samples\n", a.get("out").c_str(), static_cast<long long>(t.cols()));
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
  if (cmd == "dataset")
    return dataset(a);
  if (cmd == "train")
    return train(a);
  if (cmd == "evaluate")
    return evaluate(a);
  if (cmd == "render")
    return render(a);
  if (cmd == "predict")
    return predict(a);
  if (cmd == "plot-mse")
    return plotMse(a);
  if (cmd == "plot-fit")
    return plotFit(a);
  return usage(("unknown command '" + cmd + "'").c_str());
}
