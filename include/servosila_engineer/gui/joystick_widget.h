// A virtual joystick: drag the knob; releasing it re-centres it, which is a stop.
#pragma once

#include <QPointF>
#include <QWidget>

namespace servosila_engineer
{
namespace gui
{
class JoystickWidget : public QWidget
{
  Q_OBJECT
public:
  explicit JoystickWidget(QWidget* parent = nullptr);
  QSize sizeHint() const override { return QSize(220, 220); }
  /// The knob's position: x right +, y up +, in [-1, 1] (the unit disc).
  QPointF position() const { return pos_; }
  bool held() const { return held_; }
  /// Let go (the window lost the focus): centred, and the mouse button still down
  /// moves nothing until a new press. Emits nothing (the caller sends the zero).
  void recentre();

signals:
  /// On press, every move while held, and release (held false, position 0).
  void moved(double x, double y, bool held);

protected:
  void paintEvent(QPaintEvent*) override;
  void mousePressEvent(QMouseEvent* e) override;
  void mouseMoveEvent(QMouseEvent* e) override;
  void mouseReleaseEvent(QMouseEvent* e) override;

private:
  void moveTo(const QPointF& widget_pos);
  double radius() const;
  QPointF pos_;
  bool held_ = false;
};

}  // namespace gui
}  // namespace servosila_engineer
