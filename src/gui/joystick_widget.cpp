#include "servosila_engineer/gui/joystick_widget.h"

#include <QMouseEvent>
#include <QPainter>

#include <algorithm>
#include <cmath>

namespace servosila_engineer
{
namespace gui
{
JoystickWidget::JoystickWidget(QWidget* parent) : QWidget(parent)
{
  setMinimumSize(160, 160);
  setToolTip(tr("Drag to drive: up is forward, sideways turns. Release to stop."));
}

double JoystickWidget::radius() const
{
  return 0.5 * std::min(width(), height()) - 12.0;
}

void JoystickWidget::moveTo(const QPointF& p)
{
  const QPointF c(width() / 2.0, height() / 2.0);
  double x = (p.x() - c.x()) / radius(), y = (c.y() - p.y()) / radius();
  const double r = std::hypot(x, y);
  if (r > 1.0)
  {
    x /= r;
    y /= r;
  }
  pos_ = QPointF(x, y);
  emit moved(x, y, true);
  update();
}

void JoystickWidget::mousePressEvent(QMouseEvent* e)
{
  if (e->button() != Qt::LeftButton)
    return;
  held_ = true;
  moveTo(e->localPos());
}

void JoystickWidget::mouseMoveEvent(QMouseEvent* e)
{
  if (held_)
    moveTo(e->localPos());
}

void JoystickWidget::mouseReleaseEvent(QMouseEvent* e)
{
  if (e->button() != Qt::LeftButton || !held_)
    return;
  held_ = false;
  pos_ = QPointF();
  emit moved(0.0, 0.0, false);
  update();
}

void JoystickWidget::recentre()
{
  held_ = false;
  pos_ = QPointF();
  update();
}

void JoystickWidget::paintEvent(QPaintEvent*)
{
  QPainter p(this);
  p.setRenderHint(QPainter::Antialiasing);
  const QPointF c(width() / 2.0, height() / 2.0);
  const double r = radius();
  p.setPen(QPen(palette().color(QPalette::Mid), 2));
  p.setBrush(palette().color(QPalette::Base));
  p.drawEllipse(c, r, r);
  p.drawLine(QPointF(c.x() - r, c.y()), QPointF(c.x() + r, c.y()));
  p.drawLine(QPointF(c.x(), c.y() - r), QPointF(c.x(), c.y() + r));
  const QPointF knob(c.x() + pos_.x() * r, c.y() - pos_.y() * r);
  p.setBrush(held_ ? QColor(40, 120, 220) : palette().color(QPalette::Button));
  p.drawEllipse(knob, 18.0, 18.0);
}

}  // namespace gui
}  // namespace servosila_engineer
