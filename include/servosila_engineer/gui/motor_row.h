// One row of the GUI's motor table: a MotorState of the telemetry message, as the
// ROS side (RosLink) hands it to the window (queued, hence the metatypes).
#pragma once

#include <QMetaType>
#include <QString>
#include <QVector>

namespace servosila_engineer
{
namespace gui
{
struct MotorRow
{
  int device_id = 0;
  QString name;
  int state = 0, mode = 0;
  quint32 position = 0;
  int speed = 0, amps = 0;
  int fault = 0, faults = 0;
  QString si;  ///< the joint's angle (deg, from the bridge's joint_states) or the track's speed (m/s); "" unknown
};

}  // namespace gui
}  // namespace servosila_engineer

Q_DECLARE_METATYPE(servosila_engineer::gui::MotorRow)
Q_DECLARE_METATYPE(QVector<servosila_engineer::gui::MotorRow>)
