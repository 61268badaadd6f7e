// The thesis's object sets (../shared/spec/grasp-thesis.md, Tables 5-7) as lists of
// scene objects, and the data files' rows. ROS-free.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "servosila_engineer/grasp/scene.h"

namespace servosila_engineer
{
namespace grasp
{
/// train: the 49 training boxes (Table 5) on the 5 x 5 grid (1225 samples).
/// test1: Table 6's boxes (known heights, new lengths), test2: Table 7's (new
/// heights and lengths), each at per_object random positions on the table area of
/// the grid. test3: cylinders and glasses at random positions (2 x 25 x
/// per_object / 5). mixed: train plus cylinders and glasses on the grid. positions:
/// Table 5's boxes at per_object random positions each.
/// Random positions come from the seed.
bool datasetObjects(const std::string& set, std::uint64_t seed, int per_object, std::vector<SceneObject>* objects,
                    std::string* error);
/// "train, test1, test2, test3, mixed, positions".
std::string datasetNames();

/// n random objects in the grid's area (x 0.25..0.73, z 0.3..0.7), from the seed: one
/// in nine a cylinder, one in nine a glass, the rest boxes of Table 5's shapes, or with
/// unseen_shapes also Tables 6 and 7's (which the networks have not been trained on).
std::vector<SceneObject> randomSceneObjects(int n, std::uint64_t seed, bool unseen_shapes);

/// One row of a data file: the 7 descriptors, then x y z roll yaw pitch.
struct DataRow
{
  std::array<double, 7> features{};
  GripperPose pose;
};

/// Tab-separated, 13 numbers a row, '#' lines are comments. "" on success, else the
/// file and the line that is wrong.
std::string writeDataFile(const std::string& path, const std::vector<DataRow>& rows, const std::string& comment);
std::string readDataFile(const std::string& path, std::vector<DataRow>* rows);

/// Rows as the network's matrices: the 7 descriptors (x, 7 x N) and x y z roll (t, 4 x N).
void toMatrices(const std::vector<DataRow>& rows, Eigen::MatrixXd* x, Eigen::MatrixXd* t);
/// The same with the targets chosen by name (x, y, z, roll, yaw, pitch): t has one row
/// per name. "" on success, else the unknown name.
std::string toMatrices(const std::vector<DataRow>& rows, const std::vector<std::string>& outputs, Eigen::MatrixXd* x,
                       Eigen::MatrixXd* t);

}  // namespace grasp
}  // namespace servosila_engineer
