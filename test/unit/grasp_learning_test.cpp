// The network and its training (no ROS): the analytic Jacobian against finite
// differences, mapminmax, Nguyen-Widrow, Levenberg-Marquardt on problems with known
// answers, and model files, good and broken.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>

#include "servosila_engineer/grasp/mlp.h"

using namespace servosila_engineer::grasp;

namespace
{
Eigen::MatrixXd randomMatrix(int rows, int cols, std::mt19937_64& rng, double scale = 1.0)
{
  std::uniform_real_distribution<double> u(-scale, scale);
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i)
    m.data()[i] = u(rng);
  return m;
}

std::string tempPath(const std::string& name)
{
  const char* dir = std::getenv("TMPDIR");
  return std::string(dir ? dir : "/tmp") + "/servosila_grasp_test_" + name;
}

}  // namespace

TEST(Mlp, JacobianMatchesFiniteDifferences)
{
  std::mt19937_64 rng(7);
  Mlp net({7, 15, 10, 4});
  net.initNguyenWidrow(rng);
  ASSERT_EQ(net.numParams(), 15 * 8 + 10 * 16 + 4 * 11);
  const Eigen::MatrixXd x = randomMatrix(7, 5, rng);
  Eigen::MatrixXd j, y;
  net.jacobian(x, &j, &y);
  EXPECT_TRUE(y.isApprox(net.forward(x)));
  ASSERT_EQ(j.rows(), 5 * 4);
  ASSERT_EQ(j.cols(), net.numParams());
  const Eigen::VectorXd p0 = net.params();
  double worst = 0.0;
  const double h = 1e-6;
  for (int i = 0; i < net.numParams(); ++i)
  {
    Eigen::VectorXd p = p0;
    p(i) += h;
    net.setParams(p);
    const Eigen::MatrixXd up = net.forward(x);
    p(i) -= 2 * h;
    net.setParams(p);
    const Eigen::MatrixXd down = net.forward(x);
    const Eigen::MatrixXd fd = (up - down) / (2 * h);
    for (int s = 0; s < 5; ++s)
      for (int k = 0; k < 4; ++k)
        worst = std::max(worst, std::fabs(fd(k, s) - j(s * 4 + k, i)));
  }
  EXPECT_LT(worst, 1e-7) << "largest difference between the analytic and the numerical Jacobian";
}

TEST(Mlp, StructuredGaussNewtonSystemEqualsThePlainOne)
{
  std::mt19937_64 rng(11);
  // The thesis's network with more samples than one block per core, a small one, and
  // one without a hidden layer.
  for (const auto& sizes : {std::vector<int>{7, 15, 10, 4}, std::vector<int>{3, 5, 2}, std::vector<int>{3, 2}})
  {
    Mlp net(sizes);
    net.initNguyenWidrow(rng);
    const int n = sizes.size() == 4 ? 1300 : 40;
    const Eigen::MatrixXd x = randomMatrix(sizes.front(), n, rng);
    const Eigen::MatrixXd t = randomMatrix(sizes.back(), n, rng);
    Eigen::MatrixXd jt, y, jj, y2;
    Eigen::VectorXd je;
    net.jacobianTransposed(x, &jt, &y);
    gaussNewtonSystem(net, x, t, &jj, &je, &y2);
    const Eigen::MatrixXd e = t - y;
    const Eigen::MatrixXd want = jt * jt.transpose();
    const Eigen::VectorXd want_je = jt * Eigen::Map<const Eigen::VectorXd>(e.data(), e.size());
    ASSERT_EQ(jj.rows(), net.numParams());
    EXPECT_TRUE(y2.isApprox(y, 1e-14));
    const Eigen::MatrixXd got = jj.selfadjointView<Eigen::Lower>();
    EXPECT_LT((got - want).cwiseAbs().maxCoeff(), 1e-10 * want.cwiseAbs().maxCoeff()) << "sizes " << sizes.size();
    EXPECT_LT((je - want_je).cwiseAbs().maxCoeff(), 1e-10 * want_je.cwiseAbs().maxCoeff());
  }
}

TEST(MinMax, MapsRowsToPlusMinusOneAndBack)
{
  Eigen::MatrixXd x(3, 4);
  x << 1, 2, 3, 5,     //
      -2, -2, -2, -2,  // constant: passes through
      10, 0, 5, 2.5;
  const MinMax m = MinMax::fit(x);
  const Eigen::MatrixXd y = m.apply(x);
  EXPECT_DOUBLE_EQ(y(0, 0), -1.0);
  EXPECT_DOUBLE_EQ(y(0, 3), 1.0);
  EXPECT_DOUBLE_EQ(y(0, 2), 0.0);
  EXPECT_DOUBLE_EQ(y(1, 1), -2.0);
  EXPECT_DOUBLE_EQ(y(2, 1), -1.0);
  EXPECT_TRUE(m.reverse(y).isApprox(x));
}

TEST(Mlp, NguyenWidrowLikeInitnw)
{
  std::mt19937_64 a(3), b(3);
  Mlp n1({7, 15, 10, 4}), n2({7, 15, 10, 4});
  n1.initNguyenWidrow(a);
  n2.initNguyenWidrow(b);
  EXPECT_EQ(n1.params(), n2.params()) << "the same seed gives the same network";
  // Hidden rows: norm 2 * 0.7 * S^(1/R) (tanh's active range [-2, 2]); biases spread
  // evenly from -mag to +mag.
  const double mag1 = 2 * 0.7 * std::pow(15.0, 1.0 / 7.0);
  for (int i = 0; i < 15; ++i)
    EXPECT_NEAR(n1.weights(0).row(i).norm(), mag1, 1e-12);
  EXPECT_NEAR(std::fabs(n1.bias(0)(0)), mag1, 1e-12);
  EXPECT_NEAR(std::fabs(n1.bias(0)(14)), mag1, 1e-12);
  EXPECT_NEAR(n1.bias(0)(7), 0.0, 1e-12);
  const double mag2 = 2 * 0.7 * std::pow(10.0, 1.0 / 15.0);
  EXPECT_NEAR(n1.weights(1).row(3).norm(), mag2, 1e-12);
  EXPECT_LE(n1.weights(2).cwiseAbs().maxCoeff(), 1.0) << "the linear layer: uniform [-1, 1]";
}

TEST(LevenbergMarquardt, LinearModelInOneStep)
{
  // A linear network is linear in its parameters: with a tiny mu the first LM step
  // is the least-squares solution.
  std::mt19937_64 rng(11);
  const Eigen::MatrixXd x = randomMatrix(3, 40, rng);
  Eigen::MatrixXd w(1, 3);
  w << 0.5, -0.25, 0.75;
  const Eigen::MatrixXd t = (w * x).array() + 0.1;
  Mlp net({3, 1});
  TrainOptions o;
  o.mu = 1e-12;
  o.goal = 1e-20;
  o.epochs = 1;
  std::vector<int> all(40);
  for (int i = 0; i < 40; ++i)
    all[static_cast<std::size_t>(i)] = i;
  const TrainResult r = levenbergMarquardt(x, t, all, {}, {}, o, &net);
  EXPECT_NEAR(net.weights(0)(0, 0), 0.5, 1e-9);
  EXPECT_NEAR(net.weights(0)(0, 2), 0.75, 1e-9);
  EXPECT_NEAR(net.bias(0)(0), 0.1, 1e-9);
  EXPECT_LT(r.history.back().train_mse, 1e-18);
}

TEST(LevenbergMarquardt, FitsASmoothFunctionWithEarlyStopping)
{
  std::mt19937_64 rng(5);
  const int n = 300;
  const Eigen::MatrixXd x = randomMatrix(7, n, rng);
  Eigen::MatrixXd t(4, n);
  for (int s = 0; s < n; ++s)
  {
    const auto c = x.col(s);
    t(0, s) = 0.3 * c(0) + 0.2 * c(1) * c(2);
    t(1, s) = std::sin(c(3)) * 0.5;
    t(2, s) = c(4) * c(4) - 0.3 * c(5);
    t(3, s) = 0.7 * c(6);
  }
  Model model;
  TrainOptions o;
  o.epochs = 200;
  o.seed = 2;
  int calls = 0;
  const TrainResult r = trainLevenbergMarquardt(x, t, o, &model, [&](const EpochRecord&) { ++calls; });
  ASSERT_FALSE(r.history.empty());
  EXPECT_EQ(calls, static_cast<int>(r.history.size()));
  EXPECT_EQ(r.train_index.size(), 210u);
  EXPECT_EQ(r.val_index.size(), 45u);
  EXPECT_EQ(r.test_index.size(), 45u);
  for (std::size_t i = 1; i < r.history.size(); ++i)
    EXPECT_LE(r.history[i].train_mse, r.history[i - 1].train_mse) << "LM takes only steps that lower the error";
  double best_val = r.history[0].val_mse;
  for (const auto& h : r.history)
    best_val = std::min(best_val, h.val_mse);
  EXPECT_DOUBLE_EQ(r.returned_val_mse, best_val) << "the best validation network is returned";
  EXPECT_DOUBLE_EQ(r.returned_train_mse, r.history[static_cast<std::size_t>(r.best_epoch)].train_mse);
  EXPECT_LT(r.history[static_cast<std::size_t>(r.best_epoch)].test_mse, 1e-3) << r.stop_reason;
  // The model answers in the data's own units.
  const Eigen::MatrixXd p = model.predict(x);
  EXPECT_LT((p - t).cwiseAbs().maxCoeff(), 0.1);
}

TEST(LevenbergMarquardt, BayesianRegularisationFindsFewEffectiveParameters)
{
  // A straight line with noise, fitted by a network with 25 parameters: trainbr
  // should use only a few of them, and fit the line to about the noise's level.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 0.05);
  const int n = 200;
  const Eigen::MatrixXd x = randomMatrix(1, n, rng);
  Eigen::MatrixXd t(1, n);
  for (int s = 0; s < n; ++s)
    t(0, s) = 0.5 * x(0, s) + noise(rng);
  for (bool bayesian : {false, true})
  {
    Model model;
    model.net = Mlp({1, 8, 1});
    TrainOptions o;
    o.epochs = 300;
    o.goal = 0.0;
    o.max_fail = 1000;
    o.bayesian = bayesian;
    o.min_grad = 0.0;
    const TrainResult r = trainLevenbergMarquardt(x, t, o, &model);
    ASSERT_GT(r.history.size(), 20u) << r.stop_reason;
    const double gamma = r.history.back().effective_params;
    // The line itself, without the noise, on a fine grid.
    Eigen::MatrixXd grid(1, 101);
    for (int i = 0; i <= 100; ++i)
      grid(0, i) = -1.0 + 0.02 * i;
    const double err = (model.predict(grid) - 0.5 * grid).cwiseAbs().maxCoeff();
    if (bayesian)
    {
      EXPECT_EQ(r.train_index.size(), static_cast<std::size_t>(n)) << "every sample trains";
      EXPECT_TRUE(r.val_index.empty());
      EXPECT_GT(gamma, 1.0);
      EXPECT_LT(gamma, 8.0) << "a line needs about 2 effective parameters of 25";
      EXPECT_LT(err, 0.03) << "trainbr follows the line, not the noise";
      EXPECT_EQ(r.best_epoch, static_cast<int>(r.history.size()) - 1) << "trainbr returns the last network";
      std::printf("trainbr on a noisy line: %zu epochs (%s), gamma %.2f of 25, max error %.4f\n", r.history.size() - 1,
                  r.stop_reason.c_str(), gamma, err);
    }
    else
    {
      EXPECT_EQ(gamma, 0.0);
    }
  }
}

TEST(ModelFile, RoundTripIsExact)
{
  std::mt19937_64 rng(9);
  Model m;
  m.net.initNguyenWidrow(rng);
  m.input = MinMax::fit(randomMatrix(7, 10, rng, 100.0));
  m.output = MinMax::fit(randomMatrix(4, 10, rng, 0.5));
  const std::string path = tempPath("model.yaml");
  ASSERT_EQ(saveModel(m, path, "test: \"quoted\" provenance"), "");
  Model back;
  ASSERT_EQ(loadModel(path, &back), "");
  EXPECT_EQ(back.net.params(), m.net.params());
  const Eigen::MatrixXd x = randomMatrix(7, 3, rng, 100.0);
  EXPECT_EQ(back.predict(x), m.predict(x));
  std::remove(path.c_str());
}

TEST(ModelFile, BrokenFilesNameTheField)
{
  std::mt19937_64 rng(9);
  Model m;
  m.net.initNguyenWidrow(rng);
  m.input = MinMax::fit(randomMatrix(7, 10, rng));
  m.output = MinMax::fit(randomMatrix(4, 10, rng));
  const std::string good = tempPath("good.yaml"), bad = tempPath("bad.yaml");
  ASSERT_EQ(saveModel(m, good), "");
  std::string text;
  {
    std::ifstream f(good);
    text.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  }
  auto broken = [&](const std::string& from, const std::string& to)
  {
    std::string t = text;
    const auto at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    t.replace(at, from.size(), to);
    std::ofstream(bad) << t;
    Model out;
    return loadModel(bad, &out);
  };
  EXPECT_NE(broken("output_normalization:", "output_normalisation:").find("missing field 'output_normalization'"),
            std::string::npos);
  EXPECT_NE(broken("layers: [7, 15, 10, 4]", "layers: [7, 14, 10, 4]").find("weights[0].w"), std::string::npos);
  {
    // The first bias of layer 0 becomes NaN (same count of values).
    const auto at = text.find("    b: [") + 8;
    const std::string first = text.substr(at, text.find(',', at) - at);
    EXPECT_NE(broken("    b: [" + first + ",", "    b: [.nan,").find("'weights[0].b[0]' is not finite"),
              std::string::npos);
  }
  EXPECT_NE(broken("    b: [", "    c: [").find("missing field 'weights[0].b'"), std::string::npos);
  EXPECT_NE(broken("format: servosila_engineer/grasp_mlp", "format: other").find("'format'"), std::string::npos);
  EXPECT_NE(broken("weights:", "weights: [").find("not valid YAML"), std::string::npos);
  Model out;
  EXPECT_NE(loadModel(tempPath("does_not_exist.yaml"), &out).find("cannot read"), std::string::npos);
  std::remove(good.c_str());
  std::remove(bad.c_str());
}
