// The thesis's network (../shared/spec/grasp-thesis.md): a multilayer perceptron
// (default 7-15-10-4: tanh, tanh, linear) on mapminmax-normalised data, Nguyen-Widrow
// initialisation, and Levenberg-Marquardt training the way MATLAB's trainlm does it,
// with a seeded 70/15/15 split and early stopping. ROS-free (Eigen).
#pragma once

#include <Eigen/Dense>

#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "servosila_engineer/grasp/robot_view.h"

namespace servosila_engineer
{
namespace grasp
{
/// mapminmax: each row to [-1, 1] by the row's min and max; a constant row passes
/// through unchanged.
struct MinMax
{
  Eigen::VectorXd min, max;
  static MinMax fit(const Eigen::MatrixXd& x);  ///< x: one row per variable, one column per sample
  Eigen::MatrixXd apply(const Eigen::MatrixXd& x) const;
  Eigen::MatrixXd reverse(const Eigen::MatrixXd& y) const;
};

class Mlp
{
public:
  /// sizes: inputs, hidden layers..., outputs (at least 2 entries). Hidden layers
  /// are tanh, the output linear. Weights start at zero: call initNguyenWidrow().
  explicit Mlp(std::vector<int> sizes = {7, 15, 10, 4});

  const std::vector<int>& sizes() const { return sizes_; }
  int numParams() const;
  /// Weights and biases as one vector: per layer, W column-major, then b.
  Eigen::VectorXd params() const;
  void setParams(const Eigen::VectorXd& p);
  const Eigen::MatrixXd& weights(int layer) const { return w_[static_cast<std::size_t>(layer)]; }
  const Eigen::VectorXd& bias(int layer) const { return b_[static_cast<std::size_t>(layer)]; }
  void setLayer(int layer, const Eigen::MatrixXd& w, const Eigen::VectorXd& b);

  /// MATLAB's initnw: tanh layers get Nguyen-Widrow weights for inputs in [-1, 1],
  /// the linear output layer uniform [-1, 1] (its active range is unbounded).
  void initNguyenWidrow(std::mt19937_64& rng);

  /// Outputs for normalised inputs (one column per sample).
  Eigen::MatrixXd forward(const Eigen::MatrixXd& x) const;
  /// Jacobian of every output with respect to every parameter: row s * outputs + k
  /// is d y_k(sample s) / d params. Also returns the outputs.
  void jacobian(const Eigen::MatrixXd& x, Eigen::MatrixXd* j, Eigen::MatrixXd* y) const;
  /// The same, transposed (one contiguous column per sample and output).
  void jacobianTransposed(const Eigen::MatrixXd& x, Eigen::MatrixXd* j_t, Eigen::MatrixXd* y) const;
  /// Only the rows of jacobianTransposed for the parameters before the (linear) output
  /// layer, and that layer's inputs (last_in: one column per sample): the output
  /// layer's rows are those inputs (and 1), each for its own output only. What LM uses.
  void hiddenJacobianTransposed(const Eigen::MatrixXd& x, Eigen::MatrixXd* jh_t, Eigen::MatrixXd* last_in,
                                Eigen::MatrixXd* y) const;

private:
  void backpropagate(const Eigen::MatrixXd& x, bool output_layer, Eigen::MatrixXd* j_t, Eigen::MatrixXd* last_in,
                     Eigen::MatrixXd* y) const;
  std::vector<int> sizes_;
  std::vector<Eigen::MatrixXd> w_;
  std::vector<Eigen::VectorXd> b_;
};

struct TrainOptions
{
  int epochs = 1000;
  double goal = 5e-7;  ///< on the normalised targets' MSE
  double min_grad = 1e-7;
  double mu = 1e-3, mu_dec = 0.1, mu_inc = 10.0, mu_max = 1e10;
  int max_fail = 6;
  double train_ratio = 0.70, val_ratio = 0.15;  ///< the rest is the test part
  std::uint64_t seed = 1;
  /// MATLAB's trainbr instead of trainlm: LM on beta * SSE + alpha * SSW (the sum of
  /// squared weights), alpha and beta re-estimated every epoch from the effective
  /// number of parameters (MacKay; Foresee and Hagan). The regularisation, not a
  /// validation set, keeps it from over-fitting: every sample trains (train_ratio and
  /// val_ratio are ignored), it does not stop on the goal, and it returns the last
  /// network.
  bool bayesian = false;
};

struct EpochRecord
{
  int epoch = 0;
  double train_mse = 0.0, val_mse = 0.0, test_mse = 0.0;  ///< normalised targets
  double mu = 0.0;
  double gradient = 0.0;          ///< |gradient of the training MSE| (trainbr: of its objective)
  double effective_params = 0.0;  ///< trainbr's gamma; 0 otherwise
  double seconds = 0.0;           ///< wall time of the epoch
};

struct TrainResult
{
  std::vector<EpochRecord> history;  ///< epoch 0 is the initial network
  int best_epoch = 0;                ///< the returned network's epoch
  /// The returned network's validation MSE: the lowest of the run for trainlm, the
  /// last for trainbr; NaN without a validation set.
  double returned_val_mse = 0.0;
  double returned_train_mse = 0.0;  ///< the returned network's training MSE
  std::string stop_reason;
  std::vector<int> train_index, val_index, test_index;
};

/// A trained network with its normalisation: what a model file holds.
struct Model
{
  Mlp net;
  MinMax input, output;
  /// The targets' frame: kThesisFrame ("grasp_world", the thesis's scene) for files
  /// without a `frame` field, "base_link" for the robot's view.
  std::string frame = kThesisFrame;
  /// The outputs' names in order: x y z roll (the thesis's), or x y z pitch (the
  /// robot's view: m in `frame`, the approach pitch in degrees, -90 top, 0 side).
  std::vector<std::string> outputs{"x", "y", "z", "roll"};
  /// Set (from the file's `robot_view` block) for a network trained on the robot's
  /// view: the camera frame and pose, the observation posture, the intrinsics, the
  /// table and the segmentation's area threshold it was trained for.
  bool has_robot_view = false;
  RobotView robot_view;
  Eigen::VectorXd predict(const Eigen::VectorXd& features) const;
  Eigen::MatrixXd predict(const Eigen::MatrixXd& features) const;  ///< one column per sample
};

/// What training starts from: normalised data, the split, and *model's network
/// initialised (the first half of trainLevenbergMarquardt, for benchmarks that train
/// the same problem another way).
struct TrainingProblem
{
  Eigen::MatrixXd xn, tn;  ///< normalised inputs and targets
  std::vector<int> train, val, test;
};
TrainingProblem prepareTraining(const Eigen::MatrixXd& x, const Eigen::MatrixXd& t, const TrainOptions& options,
                                Model* model);

/// Trains *model (its sizes must fit x: inputs x samples, t: outputs x samples):
/// fits the normalisation, Nguyen-Widrow initialisation from the seed, a seeded
/// random split, Levenberg-Marquardt with early stopping, and leaves the network of
/// the best validation epoch in *model. on_epoch (optional) sees every epoch.
TrainResult trainLevenbergMarquardt(const Eigen::MatrixXd& x, const Eigen::MatrixXd& t, const TrainOptions& options,
                                    Model* model, const std::function<void(const EpochRecord&)>& on_epoch = {});

/// The Gauss-Newton system of the squared error at the network's weights, for x
/// (inputs x samples) and t (outputs x samples): the lower triangle of J'J, J'e with
/// e = t - y, and y. The output layer's blocks come from its structure (an output's
/// weights touch that output only); the hidden block is formed as symmetric rank
/// updates, one block of samples per core. Equal to the plain J'J of jacobianTransposed.
void gaussNewtonSystem(const Mlp& net, const Eigen::MatrixXd& x, const Eigen::MatrixXd& t, Eigen::MatrixXd* jj,
                       Eigen::VectorXd* je, Eigen::MatrixXd* y);

/// One LM run from the network already in *net on normalised data (the core of
/// trainLevenbergMarquardt, exposed for tests and benchmarks).
TrainResult levenbergMarquardt(const Eigen::MatrixXd& xn, const Eigen::MatrixXd& tn, const std::vector<int>& train,
                               const std::vector<int>& val, const std::vector<int>& test, const TrainOptions& options,
                               Mlp* net, const std::function<void(const EpochRecord&)>& on_epoch = {});

/// Model files: YAML (format documented in docs/grasp.md, "grasp model file").
/// "" on success, else what is wrong and where (the field's name).
std::string saveModel(const Model& model, const std::string& path, const std::string& provenance = "");
std::string loadModel(const std::string& path, Model* model);

/// "" if the model's targets are in `frame` and, when camera_frame is not empty, it was
/// trained on images of that camera (a thesis model has no camera: it refuses any);
/// else why not, naming both frames.
std::string checkModelFrame(const Model& model, const std::string& frame, const std::string& camera_frame = "");
/// The largest |angle - the model's observation posture| (rad) over the posture's
/// joints, from joint names and positions (as sensor_msgs/JointState has them). NaN
/// and *why if the model has no robot view or a joint is missing.
double postureDeviation(const Model& model, const std::vector<std::string>& names, const std::vector<double>& positions,
                        std::string* why = nullptr);

}  // namespace grasp
}  // namespace servosila_engineer
