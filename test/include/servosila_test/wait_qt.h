// Shared by the GUI tests: poll a condition while Qt's events run.
#pragma once

#include <QElapsedTimer>
#include <QTest>

namespace servosila_test
{
/// Processes Qt events in 10 ms steps until cond holds or `seconds` have passed;
/// returns its last value.
template <typename Pred>
bool waitQt(Pred cond, double seconds)
{
  QElapsedTimer t;
  t.start();
  while (t.nsecsElapsed() < static_cast<qint64>(seconds * 1e9))
  {
    if (cond())
      return true;
    QTest::qWait(10);
  }
  return cond();
}

}  // namespace servosila_test
