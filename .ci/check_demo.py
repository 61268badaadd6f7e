#!/usr/bin/env python3
"""The verdict on one run of scripts/demo, as scripts/test's check lines (TSV).

  check_demo.py DEMO_LOG EXIT_STATUS

Passes when the demo exited 0 and printed its two success lines:
  square_drive: closing error E m, A deg ...  with E <= MAX_CLOSING_ERROR, |A| <= MAX_CLOSING_ANGLE
  grasp_demo: N of M grasps within ...  with M objects tried and N/M >= MIN_GRASP_RATE
Prints one line per check: name, PASS or FAIL, detail. Always exits 0 (the verdict is
in the lines).
"""
import re
import sys

# The square's dead-reckoned closing error: the demo's leg ends wait for fresh
# odometry, so what is left is the mock's own discretisation. README quotes
# 0.000-0.001 m and 0.01-0.06 deg; the old legs timed by square_drive's clock missed
# by 0.017-0.025 m, which these limits fail.
MAX_CLOSING_ERROR = 0.005  # m
MAX_CLOSING_ANGLE = 0.5  # deg
# The thesis's model on random objects of every shape (docs/grasp.md): well above this.
MIN_GRASP_RATE = 0.7


def main():
    log, rc = sys.argv[1], int(sys.argv[2])
    text = open(log, errors='replace').read()
    checks = []
    checks.append(('scripts/demo exit status', rc == 0, '(exit %d)' % rc))
    m = re.search(r'^square_drive: closing error ([0-9.]+) m, (-?[0-9.]+) deg', text, re.M)
    if m:
        e, a = float(m.group(1)), abs(float(m.group(2)))
        checks.append(('scripts/demo: the square closes', e <= MAX_CLOSING_ERROR and a <= MAX_CLOSING_ANGLE,
                       '(closing error %.3f m, %.2f deg; at most %.3f m, %.1f deg)' %
                       (e, a, MAX_CLOSING_ERROR, MAX_CLOSING_ANGLE)))
    else:
        checks.append(('scripts/demo: the square closes', False, '(no "square_drive: closing error ... m, ... deg" line)'))
    m = re.search(r'^grasp_demo: (\d+) of (\d+) grasps within', text, re.M)
    if m:
        ok, done = int(m.group(1)), int(m.group(2))
        good = done > 0 and ok >= MIN_GRASP_RATE * done
        checks.append(('scripts/demo: the grasp part', good,
                       '(%d of %d grasps within tolerance, at least %.0f %%)' % (ok, done, 100 * MIN_GRASP_RATE)))
    else:
        checks.append(('scripts/demo: the grasp part', False, '(no "grasp_demo: N of M grasps" line)'))
    for name, good, detail in checks:
        print('%s\t%s\t%s' % (name, 'PASS' if good else 'FAIL', detail))


if __name__ == '__main__':
    main()
