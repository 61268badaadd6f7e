#include "servosila_engineer/grasp/mlp.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <thread>

namespace servosila_engineer
{
namespace grasp
{
namespace
{
unsigned workers()
{
  const unsigned hw = std::thread::hardware_concurrency();
  return std::max(1u, std::min(hw, 8u));
}

// fn(0..n-1), spread over the machine's cores.
void parallelFor(int n, const std::function<void(int)>& fn)
{
  const int t = std::min(static_cast<int>(workers()), n);
  std::vector<std::thread> pool;
  for (int w = 1; w < t; ++w)
    pool.emplace_back(
        [&, w]
        {
          for (int i = w; i < n; i += t)
            fn(i);
        });
  for (int i = 0; i < n; i += t)
    fn(i);
  for (auto& th : pool)
    th.join();
}

// The lower triangle of jt * jt' as symmetric rank updates over column blocks, one
// block per core, summed.
void gramLower(const Eigen::MatrixXd& jt, Eigen::MatrixXd* jj)
{
  const int parts = static_cast<int>(std::min<Eigen::Index>(workers(), std::max<Eigen::Index>(1, jt.cols() / 256)));
  std::vector<Eigen::MatrixXd> partial(static_cast<std::size_t>(parts));
  const Eigen::Index per = (jt.cols() + parts - 1) / parts;
  parallelFor(parts,
              [&](int p)
              {
                const Eigen::Index c0 = p * per, c1 = std::min<Eigen::Index>(jt.cols(), c0 + per);
                Eigen::MatrixXd& m = partial[static_cast<std::size_t>(p)];
                m.setZero(jt.rows(), jt.rows());
                if (c1 > c0)
                  m.selfadjointView<Eigen::Lower>().rankUpdate(jt.middleCols(c0, c1 - c0));
              });
  *jj = partial[0];
  for (std::size_t p = 1; p < partial.size(); ++p)
    jj->triangularView<Eigen::Lower>() += partial[p];
}

// tanh through exp, which Eigen vectorises for doubles (its tanh it does not): about
// 10x faster here, within 4e-16 of std::tanh, and saturating to +-1 for large |z|.
Eigen::MatrixXd tanhOf(const Eigen::MatrixXd& z)
{
  return 1.0 - 2.0 / ((2.0 * z.array()).exp() + 1.0);
}

}  // namespace

MinMax MinMax::fit(const Eigen::MatrixXd& x)
{
  MinMax m;
  m.min = x.rowwise().minCoeff();
  m.max = x.rowwise().maxCoeff();
  return m;
}

Eigen::MatrixXd MinMax::apply(const Eigen::MatrixXd& x) const
{
  Eigen::MatrixXd y = x;
  for (Eigen::Index r = 0; r < x.rows(); ++r)
  {
    const double range = max(r) - min(r);
    if (range > 0.0)
      y.row(r) = (2.0 / range) * (x.row(r).array() - min(r)) - 1.0;
  }
  return y;
}

Eigen::MatrixXd MinMax::reverse(const Eigen::MatrixXd& y) const
{
  Eigen::MatrixXd x = y;
  for (Eigen::Index r = 0; r < y.rows(); ++r)
  {
    const double range = max(r) - min(r);
    if (range > 0.0)
      x.row(r) = (y.row(r).array() + 1.0) * (range / 2.0) + min(r);
  }
  return x;
}

Mlp::Mlp(std::vector<int> sizes) : sizes_(std::move(sizes))
{
  if (sizes_.size() < 2)
    throw std::invalid_argument("Mlp: at least an input and an output layer");
  for (std::size_t l = 0; l + 1 < sizes_.size(); ++l)
  {
    if (sizes_[l] < 1 || sizes_[l + 1] < 1)
      throw std::invalid_argument("Mlp: layer sizes must be >= 1");
    w_.push_back(Eigen::MatrixXd::Zero(sizes_[l + 1], sizes_[l]));
    b_.push_back(Eigen::VectorXd::Zero(sizes_[l + 1]));
  }
}

int Mlp::numParams() const
{
  int n = 0;
  for (std::size_t l = 0; l < w_.size(); ++l)
    n += static_cast<int>(w_[l].size() + b_[l].size());
  return n;
}

Eigen::VectorXd Mlp::params() const
{
  Eigen::VectorXd p(numParams());
  Eigen::Index o = 0;
  for (std::size_t l = 0; l < w_.size(); ++l)
  {
    p.segment(o, w_[l].size()) = Eigen::Map<const Eigen::VectorXd>(w_[l].data(), w_[l].size());
    o += w_[l].size();
    p.segment(o, b_[l].size()) = b_[l];
    o += b_[l].size();
  }
  return p;
}

void Mlp::setParams(const Eigen::VectorXd& p)
{
  if (p.size() != numParams())
    throw std::invalid_argument("Mlp::setParams: wrong number of parameters");
  Eigen::Index o = 0;
  for (std::size_t l = 0; l < w_.size(); ++l)
  {
    Eigen::Map<Eigen::VectorXd>(w_[l].data(), w_[l].size()) = p.segment(o, w_[l].size());
    o += w_[l].size();
    b_[l] = p.segment(o, b_[l].size());
    o += b_[l].size();
  }
}

void Mlp::setLayer(int layer, const Eigen::MatrixXd& w, const Eigen::VectorXd& b)
{
  const auto l = static_cast<std::size_t>(layer);
  if (l >= w_.size() || w.rows() != w_[l].rows() || w.cols() != w_[l].cols() || b.size() != b_[l].size())
    throw std::invalid_argument("Mlp::setLayer: wrong shape");
  w_[l] = w;
  b_[l] = b;
}

void Mlp::initNguyenWidrow(std::mt19937_64& rng)
{
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (std::size_t l = 0; l < w_.size(); ++l)
  {
    Eigen::MatrixXd& w = w_[l];
    Eigen::VectorXd& b = b_[l];
    for (Eigen::Index i = 0; i < w.size(); ++i)
      w.data()[i] = u(rng);
    for (Eigen::Index i = 0; i < b.size(); ++i)
      b(i) = u(rng);
    if (l + 1 == w_.size())
      continue;  // linear output: uniform [-1, 1]
    // tanh's active input range is [-2, 2]; inputs (normalised, or a tanh's output)
    // lie in [-1, 1]: magnitude 0.7 S^(1/R) per row, biases spread across the range.
    const double s = static_cast<double>(w.rows()), r = static_cast<double>(w.cols());
    const double mag = 0.7 * std::pow(s, 1.0 / r);
    for (Eigen::Index i = 0; i < w.rows(); ++i)
    {
      const double norm = w.row(i).norm();
      if (norm > 0.0)
        w.row(i) *= mag / norm;
      const double spread = w.rows() == 1 ? 0.0 : -1.0 + 2.0 * static_cast<double>(i) / (s - 1.0);
      b(i) = mag * spread * (w(i, 0) >= 0.0 ? 1.0 : -1.0);
    }
    w *= 2.0;
    b *= 2.0;
  }
}

Eigen::MatrixXd Mlp::forward(const Eigen::MatrixXd& x) const
{
  Eigen::MatrixXd a = x;
  for (std::size_t l = 0; l < w_.size(); ++l)
  {
    Eigen::MatrixXd z = (w_[l] * a).colwise() + b_[l];
    if (l + 1 < w_.size())
      a = tanhOf(z);
    else
      a = std::move(z);
  }
  return a;
}

void Mlp::jacobian(const Eigen::MatrixXd& x, Eigen::MatrixXd* jac, Eigen::MatrixXd* y) const
{
  Eigen::MatrixXd jt;
  jacobianTransposed(x, &jt, y);
  *jac = jt.transpose();
}

void Mlp::jacobianTransposed(const Eigen::MatrixXd& x, Eigen::MatrixXd* jac_t, Eigen::MatrixXd* y) const
{
  backpropagate(x, true, jac_t, nullptr, y);
}

void Mlp::hiddenJacobianTransposed(const Eigen::MatrixXd& x, Eigen::MatrixXd* jh_t, Eigen::MatrixXd* last_in,
                                   Eigen::MatrixXd* y) const
{
  backpropagate(x, false, jh_t, last_in, y);
}

void Mlp::backpropagate(const Eigen::MatrixXd& x, bool output_layer, Eigen::MatrixXd* jac_t, Eigen::MatrixXd* last_in,
                        Eigen::MatrixXd* y) const
{
  const std::size_t L = w_.size();
  const Eigen::Index n = x.cols();
  const int outputs = sizes_.back();
  // Forward, keeping every layer's activations.
  std::vector<Eigen::MatrixXd> a(L + 1);
  a[0] = x;
  for (std::size_t l = 0; l < L; ++l)
  {
    Eigen::MatrixXd z = (w_[l] * a[l]).colwise() + b_[l];
    a[l + 1] = l + 1 < L ? tanhOf(z) : z;
  }
  *y = a[L];
  if (last_in)
    *last_in = a[L - 1];
  // Column s * outputs + k is d y_k(sample s) / d params: contiguous in memory.
  Eigen::MatrixXd& jt = *jac_t;
  const Eigen::Index last_params = w_[L - 1].size() + b_[L - 1].size();
  jt.resize(output_layer ? numParams() : numParams() - last_params, n * outputs);
  std::vector<Eigen::Index> offset(L);
  Eigen::Index o = 0;
  for (std::size_t l = 0; l < L; ++l)
  {
    offset[l] = o;
    o += w_[l].size() + b_[l].size();
  }
  // Back-propagate a unit sensitivity of each output through every sample at once;
  // the outputs are independent, so they are shared out between threads.
  auto output_k = [&](int k)
  {
    Eigen::MatrixXd delta = Eigen::MatrixXd::Zero(outputs, n);
    delta.row(k).setOnes();
    for (std::size_t li = L; li-- > 0;)
    {
      if (li + 1 == L && !output_layer)
      {
        if (li > 0)
          delta = (w_[li].transpose() * delta).array() * (1.0 - a[li].array().square());
        continue;
      }
      const Eigen::MatrixXd& in = a[li];
      const Eigen::Index rows = w_[li].rows(), cols = w_[li].cols();
      // d y / d W(i, j) = delta(i) in(j), stored column-major (i fastest); then d b(i) = delta(i).
      for (Eigen::Index s = 0; s < n; ++s)
      {
        double* col = jt.col(s * outputs + k).data() + offset[li];
        const double* d = delta.col(s).data();
        for (Eigen::Index j = 0; j < cols; ++j)
        {
          const double v = in(j, s);
          for (Eigen::Index i = 0; i < rows; ++i)
            col[j * rows + i] = d[i] * v;
        }
        for (Eigen::Index i = 0; i < rows; ++i)
          col[rows * cols + i] = d[i];
      }
      if (li > 0)
        delta = (w_[li].transpose() * delta).array() * (1.0 - a[li].array().square());
    }
  };
  parallelFor(outputs, output_k);
}

Eigen::VectorXd Model::predict(const Eigen::VectorXd& features) const
{
  return predict(Eigen::MatrixXd(features)).col(0);
}

Eigen::MatrixXd Model::predict(const Eigen::MatrixXd& features) const
{
  return output.reverse(net.forward(input.apply(features)));
}

namespace
{
Eigen::MatrixXd columns(const Eigen::MatrixXd& m, const std::vector<int>& idx)
{
  Eigen::MatrixXd r(m.rows(), static_cast<Eigen::Index>(idx.size()));
  for (std::size_t i = 0; i < idx.size(); ++i)
    r.col(static_cast<Eigen::Index>(i)) = m.col(idx[i]);
  return r;
}

double mse(const Mlp& net, const Eigen::MatrixXd& x, const Eigen::MatrixXd& t)
{
  if (x.cols() == 0)
    return 0.0;
  return (t - net.forward(x)).squaredNorm() / static_cast<double>(t.size());
}

}  // namespace

void gaussNewtonSystem(const Mlp& net, const Eigen::MatrixXd& x, const Eigen::MatrixXd& t, Eigen::MatrixXd* jj,
                       Eigen::VectorXd* je, Eigen::MatrixXd* y)
{
  Eigen::MatrixXd jh, h;
  net.hiddenJacobianTransposed(x, &jh, &h, y);
  const Eigen::Index n = x.cols(), outputs = t.rows(), nh = jh.rows(), hidden = h.rows();
  const Eigen::Index np = net.numParams();
  const Eigen::MatrixXd e = t - *y;
  // The output layer's inputs and 1 (its bias).
  Eigen::MatrixXd hb(hidden + 1, n);
  hb.topRows(hidden) = h;
  hb.row(hidden).setOnes();
  // Output parameter of input j (j == hidden: the bias) and output k.
  auto out = [&](Eigen::Index j, Eigen::Index k) { return nh + (j < hidden ? j * outputs + k : hidden * outputs + k); };
  jj->setZero(np, np);
  je->resize(np);
  if (nh > 0)
  {
    Eigen::MatrixXd jhh;
    gramLower(jh, &jhh);
    jj->topLeftCorner(nh, nh) = jhh;
    // J'e of the hidden part: column s * outputs + k of J' goes with e(k, s).
    je->head(nh) = jh * Eigen::Map<const Eigen::VectorXd>(e.data(), e.size());
  }
  const Eigen::MatrixXd g = hb * hb.transpose();  // the same block for every output
  const Eigen::MatrixXd eh = e * hb.transpose();  // outputs x (hidden + 1)
  for (Eigen::Index k = 0; k < outputs; ++k)
  {
    for (Eigen::Index j = 0; j <= hidden; ++j)
    {
      (*je)(out(j, k)) = eh(k, j);
      for (Eigen::Index i = 0; i <= hidden; ++i)
        if (out(i, k) >= out(j, k))
          (*jj)(out(i, k), out(j, k)) = g(i, j);
    }
    if (nh == 0)
      continue;
    // The hidden rows of output k's columns against that output's layer inputs.
    const Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>> jk(jh.data() + k * nh, nh, n,
                                                                        Eigen::OuterStride<>(outputs * nh));
    const Eigen::MatrixXd c = hb * jk.transpose();  // (hidden + 1) x nh
    for (Eigen::Index j = 0; j <= hidden; ++j)
      jj->row(out(j, k)).head(nh) = c.row(j);
  }
}

namespace
{
// trainbr's Bayesian regularisation (MacKay): the objective is beta * SSE + alpha * SSW,
// with gamma the effective number of parameters. trainlm is alpha 0, beta 1.
struct BayesianState
{
  double alpha = 0.0, beta = 1.0, gamma = 0.0;

  /// alpha and beta from gamma and this network's errors (q: number of targets).
  void update(double sse, double ssw, double q)
  {
    alpha = ssw > 0.0 ? gamma / (2.0 * ssw) : 1.0;
    beta = sse > 0.0 ? (q - gamma) / (2.0 * sse) : 1.0;
    if (beta <= 0.0)
      beta = 1.0;
  }

  /// gamma = N - alpha tr((beta J'J + alpha I)^-1), from the regularised J'J of
  /// this epoch (lower triangle); false if it is not positive definite (kept).
  bool reestimate(const Eigen::MatrixXd& jj_lower, int np)
  {
    Eigen::MatrixXd h = jj_lower.selfadjointView<Eigen::Lower>();
    const Eigen::LLT<Eigen::MatrixXd> llt(h);
    if (llt.info() != Eigen::Success)
      return false;
    // tr(H^-1) = |L^-1|^2 (Frobenius) for H = L L'.
    const Eigen::MatrixXd linv = llt.matrixL().solve(Eigen::MatrixXd::Identity(np, np));
    gamma = std::max(0.0, std::min<double>(np, np - alpha * linv.squaredNorm()));
    return true;
  }

  /// The objective's Gauss-Newton system from the SSE's (J'J, J'e at weights w):
  /// beta J'J + alpha I, beta J'e - alpha w.
  void regularise(const Eigen::VectorXd& w, Eigen::MatrixXd* jj, Eigen::VectorXd* je) const
  {
    *jj *= beta;
    jj->diagonal().array() += alpha;
    *je = beta * *je - alpha * w;
  }
};

// trainlm returns the network of the lowest validation MSE; trainbr (or no
// validation set) the last one.
struct ReturnedNetwork
{
  Eigen::VectorXd x;
  double train_mse = 0.0, best_val = 0.0;
  int epoch = 0;
  int fails = 0;  // validation: max_fail rises in a row stop trainlm

  /// Takes the epoch's network (weights w, training MSE perf) if it is the one to
  /// return so far, else counts a validation failure.
  void consider(const EpochRecord& rec, bool have_val, bool bayesian, const Eigen::VectorXd& w, double perf)
  {
    const bool better = have_val && rec.epoch > 0 && rec.val_mse < best_val;
    if (!have_val || bayesian || better || rec.epoch == 0)
    {
      x = w;
      train_mse = perf;
      epoch = rec.epoch;
      if (have_val)
        best_val = rec.val_mse;
      fails = 0;
    }
    else
    {
      ++fails;
    }
  }
};

// One Levenberg-Marquardt step: solves (J'J + mu I) d = J'e, raising mu by mu_inc
// until the objective drops. On success *x, *perf and *mu (lowered by mu_dec) are
// the new ones; false once mu passed mu_max (nothing changed but mu).
template <typename Objective>
bool lmStep(Mlp* net, const Eigen::MatrixXd& jj, const Eigen::VectorXd& je, const Eigen::MatrixXd& xt,
            const Eigen::MatrixXd& tt, const TrainOptions& opt, const Objective& objective, double* mu,
            Eigen::VectorXd* x, double* perf)
{
  const auto np = jj.rows();
  Eigen::MatrixXd a(np, np);
  while (*mu <= opt.mu_max)
  {
    a = jj.selfadjointView<Eigen::Lower>();
    a.diagonal().array() += *mu;
    // J'J + mu I is symmetric positive definite for mu > 0: Cholesky, with LDLT as
    // the fallback when rounding makes it fail.
    const Eigen::LLT<Eigen::MatrixXd> llt(a);
    const Eigen::VectorXd d = llt.info() == Eigen::Success ? Eigen::VectorXd(llt.solve(je))
                                                           : Eigen::VectorXd(Eigen::LDLT<Eigen::MatrixXd>(a).solve(je));
    const Eigen::VectorXd x2 = *x + d;
    net->setParams(x2);
    const double perf2 = d.allFinite() ? mse(*net, xt, tt) : std::numeric_limits<double>::infinity();
    if (objective(perf2, x2) < objective(*perf, *x))
    {
      *x = x2;
      *perf = perf2;
      *mu = std::max(*mu * opt.mu_dec, 1e-20);
      return true;
    }
    *mu *= opt.mu_inc;
  }
  return false;
}

// MATLAB's stopping rules, in its order; "" to go on.
std::string stopReason(const TrainOptions& opt, bool bayesian, double perf, double gradient, double mu, int fails,
                       int epoch)
{
  if (perf <= opt.goal && !bayesian)
    return "performance goal met";
  if (gradient < opt.min_grad)
    return "minimum gradient reached";
  if (mu > opt.mu_max)
    return "mu reached its maximum";
  if (fails >= opt.max_fail)
    return "validation stop (" + std::to_string(opt.max_fail) + " failures in a row)";
  if (epoch >= opt.epochs)
    return "maximum epochs reached";
  return "";
}

}  // namespace

TrainResult levenbergMarquardt(const Eigen::MatrixXd& xn, const Eigen::MatrixXd& tn, const std::vector<int>& train,
                               const std::vector<int>& val, const std::vector<int>& test, const TrainOptions& opt,
                               Mlp* net, const std::function<void(const EpochRecord&)>& on_epoch)
{
  using Clock = std::chrono::steady_clock;
  TrainResult r;
  r.train_index = train;
  r.val_index = val;
  r.test_index = test;
  const Eigen::MatrixXd xt = columns(xn, train), tt = columns(tn, train);
  const Eigen::MatrixXd xv = columns(xn, val), tv = columns(tn, val);
  const Eigen::MatrixXd xs = columns(xn, test), ts = columns(tn, test);
  const double q = static_cast<double>(tt.size());
  const int np = net->numParams();
  Eigen::MatrixXd y, jj(np, np);
  Eigen::VectorXd x = net->params();
  double mu = opt.mu;
  double perf = mse(*net, xt, tt);
  const bool bayesian = opt.bayesian;
  BayesianState bayes;
  if (bayesian)
  {
    bayes.gamma = np;  // trainbr starts from all parameters
    bayes.update(perf * q, x.squaredNorm(), q);
  }
  const auto objective = [&](double mse_value, const Eigen::VectorXd& w)
  { return bayesian ? bayes.beta * mse_value * q + bayes.alpha * w.squaredNorm() : mse_value; };
  ReturnedNetwork returned;
  returned.x = x;
  returned.train_mse = perf;
  returned.best_val = val.empty() ? 0.0 : mse(*net, xv, tv);
  for (int epoch = 0;; ++epoch)
  {
    const auto t0 = Clock::now();
    net->setParams(x);
    Eigen::VectorXd je;
    gaussNewtonSystem(*net, xt, tt, &jj, &je, &y);
    if (bayesian)
      bayes.regularise(x, &jj, &je);
    EpochRecord rec;
    rec.epoch = epoch;
    rec.train_mse = perf;
    rec.val_mse = val.empty() ? perf : mse(*net, xv, tv);
    rec.test_mse = mse(*net, xs, ts);
    rec.mu = mu;
    rec.gradient = 2.0 * je.norm() / q;
    rec.effective_params = bayes.gamma;
    returned.consider(rec, !val.empty(), bayesian, x, perf);
    const std::string stop = stopReason(opt, bayesian, perf, rec.gradient, mu, returned.fails, epoch);
    if (stop.empty() && lmStep(net, jj, je, xt, tt, opt, objective, &mu, &x, &perf) && bayesian &&
        bayes.reestimate(jj, np))
      bayes.update(perf * q, x.squaredNorm(), q);
    net->setParams(x);
    rec.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    r.history.push_back(rec);
    if (on_epoch)
      on_epoch(rec);
    if (!stop.empty())
    {
      r.stop_reason = stop;
      break;
    }
  }
  net->setParams(returned.x);
  r.best_epoch = returned.epoch;
  r.returned_train_mse = returned.train_mse;
  r.returned_val_mse = val.empty() ? std::numeric_limits<double>::quiet_NaN() : returned.best_val;
  return r;
}

TrainResult trainLevenbergMarquardt(const Eigen::MatrixXd& x, const Eigen::MatrixXd& t, const TrainOptions& opt,
                                    Model* model, const std::function<void(const EpochRecord&)>& on_epoch)
{
  const TrainingProblem p = prepareTraining(x, t, opt, model);
  return levenbergMarquardt(p.xn, p.tn, p.train, p.val, p.test, opt, &model->net, on_epoch);
}

TrainingProblem prepareTraining(const Eigen::MatrixXd& x, const Eigen::MatrixXd& t, const TrainOptions& opt,
                                Model* model)
{
  const auto& sizes = model->net.sizes();
  if (x.rows() != sizes.front() || t.rows() != sizes.back() || x.cols() != t.cols() || x.cols() < 3)
    throw std::invalid_argument("trainLevenbergMarquardt: the data do not fit the network (inputs " +
                                std::to_string(x.rows()) + ", targets " + std::to_string(t.rows()) + ", samples " +
                                std::to_string(x.cols()) + ")");
  model->input = MinMax::fit(x);
  model->output = MinMax::fit(t);
  std::mt19937_64 rng(opt.seed);
  model->net.initNguyenWidrow(rng);
  // dividerand: a seeded random permutation, cut 70/15/15.
  std::vector<int> idx(static_cast<std::size_t>(x.cols()));
  std::iota(idx.begin(), idx.end(), 0);
  std::shuffle(idx.begin(), idx.end(), rng);
  const auto n = idx.size();
  const auto n_train = static_cast<std::size_t>(std::llround(opt.train_ratio * static_cast<double>(n)));
  const auto n_val = static_cast<std::size_t>(std::llround(opt.val_ratio * static_cast<double>(n)));
  TrainingProblem p;
  if (opt.bayesian)
  {
    p.train = idx;  // trainbr needs no validation set: every sample trains
    p.xn = model->input.apply(x);
    p.tn = model->output.apply(t);
    return p;
  }
  p.train.assign(idx.begin(), idx.begin() + static_cast<long>(n_train));
  p.val.assign(idx.begin() + static_cast<long>(n_train), idx.begin() + static_cast<long>(n_train + n_val));
  p.test.assign(idx.begin() + static_cast<long>(n_train + n_val), idx.end());
  p.xn = model->input.apply(x);
  p.tn = model->output.apply(t);
  return p;
}

}  // namespace grasp
}  // namespace servosila_engineer
