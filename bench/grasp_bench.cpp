// The grasp experiment's speed figures (docs/grasp.md), and the export and
// comparison for a reference Levenberg-Marquardt (bench/grasp_lm_reference.py). ROS-free.
//   grasp_bench speed      [--runs N] [--samples N]
//   grasp_bench lm-export  --data FILE --out DIR [--seed N]
//   grasp_bench lm-compare --dir DIR [--plot PNG]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "grasp_plots.h"
#include "servosila_engineer/grasp/datasets.h"
#include "servosila_engineer/grasp/mlp.h"
#include "servosila_engineer/grasp/renderer.h"
#include "servosila_engineer/grasp/vision.h"

using namespace servosila_engineer::grasp;
using Clock = std::chrono::steady_clock;

namespace
{
double since(Clock::time_point t0)
{
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double median(std::vector<double> v)
{
  if (v.empty())
    return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

std::map<std::string, std::string> options(int argc, char** argv, int from)
{
  std::map<std::string, std::string> o;
  for (int i = from; i + 1 < argc; i += 2)
    o[std::string(argv[i]).substr(2)] = argv[i + 1];
  return o;
}

int number(const std::map<std::string, std::string>& o, const std::string& k, int fallback)
{
  const auto it = o.find(k);
  return it == o.end() ? fallback : std::stoi(it->second);
}

// Dataset generation, `runs` times over `objects`; *rows gets the last run's rows.
void benchGeneration(SceneRenderer& renderer, const std::vector<SceneObject>& objects, int runs,
                     std::vector<DataRow>* rows)
{
  RegionFinder finder;
  std::vector<double> rates, render_ms, describe_ms;
  std::printf(
      "dataset generation, %zu samples of the training set (render + readback + segmentation + "
      "descriptors):\n",
      objects.size());
  for (int run = 0; run < runs; ++run)
  {
    rows->clear();
    std::vector<double> r_ms, d_ms;
    const auto t0 = Clock::now();
    for (const auto& obj : objects)
    {
      const auto a = Clock::now();
      RgbaFrame f;
      const std::string e = renderer.renderRgba(obj, nullptr, &f);
      const auto b = Clock::now();
      Descriptors d;
      if (e.empty() && finder.describe(f.data, f.width, f.height, f.stride, &d, nullptr, 4))
        rows->push_back(DataRow{d.features(), groundTruthGrasp(obj)});
      r_ms.push_back(1e3 * std::chrono::duration<double>(b - a).count());
      d_ms.push_back(1e3 * since(b));
    }
    const double s = since(t0);
    rates.push_back(static_cast<double>(objects.size()) / s);
    render_ms.push_back(median(r_ms));
    describe_ms.push_back(median(d_ms));
    std::printf("  run %d: %.0f samples/s (render %.2f ms, describe %.2f ms per sample, medians)\n", run + 1,
                rates.back(), render_ms.back(), describe_ms.back());
  }
  std::printf("  median: %.0f samples/s (render %.2f ms, describe %.2f ms); target >= 200\n", median(rates),
              median(render_ms), median(describe_ms));
}

// Levenberg-Marquardt training on rows, seeds 1..runs.
void benchTraining(const std::vector<DataRow>& rows, int runs)
{
  Eigen::MatrixXd x, t;
  toMatrices(rows, &x, &t);
  std::printf("Levenberg-Marquardt, 7-15-10-4 on %zu samples (70/15/15), seeds 1..%d:\n", rows.size(), runs);
  std::vector<double> per_epoch, gn_ms, solve_ms;
  for (int run = 0; run < runs; ++run)
  {
    TrainOptions opt;
    opt.seed = static_cast<std::uint64_t>(run + 1);
    Model model;
    std::vector<double> epoch_ms;
    const TrainResult r =
        trainLevenbergMarquardt(x, t, opt, &model, [&](const EpochRecord& h) { epoch_ms.push_back(1e3 * h.seconds); });
    per_epoch.push_back(median(epoch_ms));
    // The epoch's two parts on the final network: the Gauss-Newton system, and one
    // damped solve (an epoch has one or more of those).
    const TrainingProblem p = prepareTraining(x, t, opt, &model);
    Eigen::MatrixXd xt(7, static_cast<Eigen::Index>(p.train.size())), tt(4, xt.cols()), jj, y;
    for (std::size_t i = 0; i < p.train.size(); ++i)
    {
      xt.col(static_cast<Eigen::Index>(i)) = p.xn.col(p.train[i]);
      tt.col(static_cast<Eigen::Index>(i)) = p.tn.col(p.train[i]);
    }
    Eigen::VectorXd je;
    std::vector<double> g, sv;
    for (int k = 0; k < 20; ++k)
    {
      auto a = Clock::now();
      gaussNewtonSystem(model.net, xt, tt, &jj, &je, &y);
      g.push_back(1e3 * since(a));
      a = Clock::now();
      Eigen::MatrixXd m = jj;
      m.diagonal().array() += 1e-3;
      const Eigen::LLT<Eigen::MatrixXd, Eigen::Lower> llt(m);
      const Eigen::VectorXd d = llt.solve(je);
      Mlp trial = model.net;
      trial.setParams(trial.params() + d);
      const double mse = (tt - trial.forward(xt)).squaredNorm();
      sv.push_back(1e3 * since(a) + 0.0 * mse);
    }
    gn_ms.push_back(median(g));
    solve_ms.push_back(median(sv));
    std::printf(
        "  seed %d: %zu epochs (%s), %.2f ms per epoch (median); J'J and J'e %.2f ms, one damped step %.2f "
        "ms\n",
        run + 1, r.history.size() - 1, r.stop_reason.c_str(), per_epoch.back(), gn_ms.back(), solve_ms.back());
  }
  std::printf("  median: %.2f ms per epoch (J'J and J'e %.2f ms, damped step %.2f ms); target <= 10\n",
              median(per_epoch), median(gn_ms), median(solve_ms));
}

int speed(const std::map<std::string, std::string>& o)
{
  const int runs = number(o, "runs", 5), samples = number(o, "samples", 1225);
  std::vector<SceneObject> objects;
  std::string e;
  datasetObjects("train", 1, 5, &objects, &e);
  if (samples < static_cast<int>(objects.size()))
    objects.resize(static_cast<std::size_t>(samples));
  SceneRenderer renderer;
  if (!renderer.ok())
  {
    std::fprintf(stderr, "grasp_bench: %s\n", renderer.error().c_str());
    return 1;
  }
  std::printf("renderer: %s\n", renderer.context()->describe().c_str());
  std::vector<DataRow> rows;
  benchGeneration(renderer, objects, runs, &rows);
  if (rows.size() != objects.size())
  {
    std::fprintf(stderr, "grasp_bench: %zu of %zu samples had no region\n", objects.size() - rows.size(),
                 objects.size());
    return 1;
  }
  benchTraining(rows, runs);
  return 0;
}

bool writeMatrix(const std::string& path, const Eigen::MatrixXd& m)
{
  std::ofstream f(path);
  f.precision(17);
  for (Eigen::Index r = 0; r < m.rows(); ++r)
  {
    for (Eigen::Index c = 0; c < m.cols(); ++c)
      f << (c ? " " : "") << m(r, c);
    f << "\n";
  }
  return static_cast<bool>(f);
}

// The problem as trainLevenbergMarquardt sets it up (normalised data, split, initial
// weights), and our LM's epochs on it.
int lmExport(const std::map<std::string, std::string>& o)
{
  if (!o.count("data") || !o.count("out"))
  {
    std::fprintf(stderr, "usage: grasp_bench lm-export --data FILE --out DIR [--seed N]\n");
    return 2;
  }
  std::vector<DataRow> rows;
  std::string e = readDataFile(o.at("data"), &rows);
  if (!e.empty())
  {
    std::fprintf(stderr, "grasp_bench: %s\n", e.c_str());
    return 1;
  }
  Eigen::MatrixXd x, t;
  toMatrices(rows, &x, &t);
  TrainOptions opt;
  opt.seed = static_cast<std::uint64_t>(number(o, "seed", 1));
  Model model;
  const TrainingProblem p = prepareTraining(x, t, opt, &model);
  const std::string dir = o.at("out");
  std::ofstream sizes(dir + "/sizes.txt"), split(dir + "/split.txt");
  for (int s : model.net.sizes())
    sizes << s << " ";
  sizes << "\n";
  for (const auto* part : {&p.train, &p.val, &p.test})
  {
    for (std::size_t i = 0; i < part->size(); ++i)
      split << (i ? " " : "") << (*part)[i];
    split << "\n";
  }
  if (!writeMatrix(dir + "/x.txt", p.xn.transpose()) || !writeMatrix(dir + "/t.txt", p.tn.transpose()) ||
      !writeMatrix(dir + "/init.txt", model.net.params()) || !sizes || !split)
  {
    std::fprintf(stderr, "grasp_bench: cannot write to %s\n", dir.c_str());
    return 1;
  }
  std::ofstream log(dir + "/ours.csv");
  log << "epoch,train_mse,val_mse,seconds\n";
  log.precision(10);
  double total = 0.0;
  const TrainResult r = levenbergMarquardt(p.xn, p.tn, p.train, p.val, p.test, opt, &model.net,
                                           [&](const EpochRecord& h)
                                           {
                                             total += h.seconds;
                                             log << h.epoch << "," << h.train_mse << "," << h.val_mse << "," << total
                                                 << "\n";
                                           });
  std::printf("ours: %zu epochs (%s), %.2f s\n", r.history.size() - 1, r.stop_reason.c_str(), total);
  return 0;
}

struct Curve
{
  std::vector<double> epoch, train, val, seconds;
};

bool readCurve(const std::string& path, Curve* c)
{
  std::ifstream f(path);
  std::string line;
  if (!std::getline(f, line))
    return false;
  while (std::getline(f, line))
  {
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream s(line);
    double a, b, v, sec;
    if (s >> a >> b >> v >> sec)
    {
      c->epoch.push_back(a);
      c->train.push_back(b);
      c->val.push_back(v);
      c->seconds.push_back(sec);
    }
  }
  return !c->epoch.empty();
}

int lmCompare(const std::map<std::string, std::string>& o)
{
  if (!o.count("dir"))
  {
    std::fprintf(stderr, "usage: grasp_bench lm-compare --dir DIR [--plot PNG]\n");
    return 2;
  }
  const std::string dir = o.at("dir");
  Curve ours, ref;
  if (!readCurve(dir + "/ours.csv", &ours) || !readCurve(dir + "/reference.csv", &ref))
  {
    std::fprintf(stderr, "grasp_bench: %s/ours.csv or reference.csv missing or empty\n", dir.c_str());
    return 1;
  }
  std::printf("epoch by epoch, training MSE (normalised targets), same data, split and initial weights:\n");
  std::printf("%6s %14s %14s %14s %14s\n", "epoch", "ours", "scipy lm", "ours val", "scipy val");
  const int marks[] = {0, 1, 2, 3, 5, 10, 20, 50, 100, 150, 200, 250, 300, 400, 500, 700, 1000};
  for (int m : marks)
  {
    const auto at = [&](const Curve& c, const std::vector<double>& v) -> std::string
    {
      if (static_cast<std::size_t>(m) >= c.epoch.size())
        return "-";
      char b[32];
      std::snprintf(b, sizeof b, "%.4e", v[static_cast<std::size_t>(m)]);
      return b;
    };
    if (static_cast<std::size_t>(m) >= ours.epoch.size() && static_cast<std::size_t>(m) >= ref.epoch.size())
      break;
    std::printf("%6d %14s %14s %14s %14s\n", m, at(ours, ours.train).c_str(), at(ref, ref.train).c_str(),
                at(ours, ours.val).c_str(), at(ref, ref.val).c_str());
  }
  const double ours_ms =
      1e3 * ours.seconds.back() / static_cast<double>(std::max<std::size_t>(1, ours.epoch.size() - 1));
  const double ref_ms = 1e3 * ref.seconds.back() / static_cast<double>(std::max<std::size_t>(1, ref.epoch.size() - 1));
  std::printf("ours: %zu epochs, final training MSE %.4e, %.2f ms per epoch\n", ours.epoch.size() - 1,
              ours.train.back(), ours_ms);
  std::printf("scipy.optimize.least_squares(method='lm'): %zu epochs, final training MSE %.4e, %.2f ms per epoch\n",
              ref.epoch.size() - 1, ref.train.back(), ref_ms);
  std::printf("time per epoch, ours / scipy: %.3f; whole run, ours %.2f s / scipy %.2f s: %.3f\n", ours_ms / ref_ms,
              ours.seconds.back(), ref.seconds.back(), ours.seconds.back() / ref.seconds.back());
  if (o.count("plot"))
  {
    Series a{"ours, training", ours.epoch, ours.train, 200, 80, 0};
    Series b{"scipy lm, training", ref.epoch, ref.train, 0, 110, 230};
    Series c{"ours, validation", ours.epoch, ours.val, 230, 180, 120};
    Series d{"scipy lm, validation", ref.epoch, ref.val, 120, 190, 250};
    const std::string err = plotLogLines(o.at("plot"), "Levenberg-Marquardt: ours against scipy (same start)", "epoch",
                                         "MSE (normalised targets)", {a, b, c, d}, 5e-7, "goal 5e-7");
    if (!err.empty())
    {
      std::fprintf(stderr, "grasp_bench: %s\n", err.c_str());
      return 1;
    }
    std::printf("plot: %s\n", o.at("plot").c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv)
{
  const std::string cmd = argc > 1 ? argv[1] : "";
  const auto o = options(argc, argv, 2);
  if (cmd == "speed")
    return speed(o);
  if (cmd == "lm-export")
    return lmExport(o);
  if (cmd == "lm-compare")
    return lmCompare(o);
  std::fprintf(stderr,
               "usage: grasp_bench speed [--runs N] [--samples N]\n"
               "       grasp_bench lm-export --data FILE --out DIR [--seed N]\n"
               "       grasp_bench lm-compare --dir DIR [--plot PNG]\n");
  return 2;
}
