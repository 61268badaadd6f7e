#!/usr/bin/env python3
"""Figures and checks of the link test (test/link/run_link_test) from its logs.

  analyze.py DIR XML

DIR holds cmd_vel.csv (cmd_vel_probe.py: index, publish time, linear.x), mock.csv
(mock_robot --record: receive time, frame type, 16 axes, ...), phases.txt (name,
before its profile was applied, after, end; wall clock in us), alive.txt
(name pid 0|1 after the outage) and exit.txt (name, exit status at the end). Writes a
JUnit XML file, one testcase per check with its figure in the message and in
system-out, and prints one line of figures.

LIMITS below is the one table of pass limits. "strict" is for a real machine (a real
kernel with netem or a real radio link, a CPU at its own speed); "guest" holds the
allowances for the V4L2 test machine (qemu TCG, about 10x slower CPU), chosen with
SERVOSILA_IN_GUEST=1 (set by scripts/v4l2-guest) or LINK_TEST_LIMITS=strict|guest.
"""
import json
import math
import os
import sys
import xml.etree.ElementTree as ET

CMD_TIMEOUT = 0.5  # the bridge's ~cmd_timeout in the test (config/teleop.yaml's default)
LINEAR_SCALE = 72021.73913  # API units per m/s (the bridge's default ~linear_scale)

# Latency of cmd_vel -> control packet at the mock, ms. The profiles' one-way delay
# is 5 +- 2 ms (good) and 30 +- 10 ms (poor); a lost TCP segment is resent after
# the tail-loss probe or the retransmission timeout (200 ms minimum in Linux), so
# p99 is set by the loss, p50 by the delay.
LIMITS = {
    'strict': {
        'clear_p50_ms': 5, 'clear_p99_ms': 20,
        'good_p50_ms': 12, 'good_p99_ms': 300,
        'poor_p50_ms': 45, 'poor_p99_ms': 600,
        'stop_after_last_s': CMD_TIMEOUT + 0.3,  # the brief's limit, the same everywhere
        # TCP's back-off: a segment lost at the outage's start is resent after 1, 3, 7, 15
        # RTOs (RTO >= 200 ms), so the first resend after a 2 s outage can come up to
        # ~2 s after the link is back, and 4 s if that one is lost as well.
        'resume_after_outage_s': 5.0,
    },
    # Under TCG, rospy's publish() and the bridge's callback cost 10x more CPU time:
    # + 15 ms at p50 and + 100 ms at p99 on every profile; nothing else changes.
    'guest': {
        'clear_p50_ms': 20, 'clear_p99_ms': 120,
        'good_p50_ms': 27, 'good_p99_ms': 400,
        'poor_p50_ms': 60, 'poor_p99_ms': 700,
        'stop_after_last_s': CMD_TIMEOUT + 0.3,
        'resume_after_outage_s': 5.0,
    },
}


def limits():
    name = os.environ.get('LINK_TEST_LIMITS') or ('guest' if os.environ.get('SERVOSILA_IN_GUEST') == '1' else 'strict')
    return name, LIMITS[name]


def percentile(values, p):
    if not values:
        return float('nan')
    s = sorted(values)
    return s[min(len(s) - 1, int(round(p / 100.0 * (len(s) - 1))))]


def read_csv(path):
    rows = []
    if os.path.exists(path):
        with open(path) as f:
            for line in f:
                parts = line.strip().split(',')
                if len(parts) >= 3:
                    try:
                        rows.append([float(x) for x in parts])
                    except ValueError:
                        pass
    return rows


def read_phases(path):
    phases = {}
    if os.path.exists(path):
        with open(path) as f:
            for line in f:
                p = line.split()
                if len(p) == 4:
                    phases[p[0]] = tuple(float(x) * 1e-6 for x in p[1:])  # us
    return phases


class Report:
    def __init__(self):
        self.cases = []  # (name, ok, figure, detail)

    def add(self, name, ok, figure, detail=''):
        self.cases.append((name, bool(ok), figure, detail))

    def write(self, path, suite):
        root = ET.Element('testsuite', name=suite, tests=str(len(self.cases)),
                          failures=str(sum(1 for c in self.cases if not c[1])), errors='0')
        for name, ok, figure, detail in self.cases:
            case = ET.SubElement(root, 'testcase', classname=suite, name=name, status='run', time='0')
            if not ok:
                ET.SubElement(case, 'failure', message=figure, type='failure').text = detail or figure
            ET.SubElement(case, 'system-out').text = figure + ('\n' + detail if detail else '')
        ET.ElementTree(root).write(path, encoding='utf-8', xml_declaration=True)


def main():
    d, xml_path = sys.argv[1], sys.argv[2]
    limit_name, lim = limits()
    report = Report()
    cmds = read_csv(os.path.join(d, 'cmd_vel.csv'))  # k, t, v
    mock = read_csv(os.path.join(d, 'mock.csv'))  # t, frame type, axis0..15, ...
    phases = read_phases(os.path.join(d, 'phases.txt'))
    # The mock's records: time, commanded units (-AXIS[1] with the default inversion), AXIS[0].
    recs = [(r[0], -r[3], r[2]) for r in mock if len(r) >= 4]
    recs.sort()
    # Each command's first control packet at the mock: the first record at or after its
    # publish time whose linear units are within 30 of its own (neighbours are 144 apart).
    delivered = {}
    j0 = 0
    for k, t, v in cmds:
        units = v * LINEAR_SCALE
        while j0 < len(recs) and recs[j0][0] < t - 0.002:
            j0 += 1
        for j in range(j0, len(recs)):
            if recs[j][0] > t + 8.0:
                break
            if abs(recs[j][1] - units) < 30:
                delivered[int(k)] = recs[j][0] - t
                break
    figures = []
    for name in ('clear', 'good', 'poor'):
        if name not in phases:
            report.add('latency_%s' % name, False, 'phase %s did not run' % name)
            continue
        _, a, b = phases[name]
        ks = [int(k) for k, t, v in cmds if a + 1.0 <= t < b - 0.5]  # 1 s to settle after a switch
        lat = [delivered[k] * 1000.0 for k in ks if k in delivered]
        stops = sum(1 for r in recs if a <= r[0] < b and r[1] == 0 and r[2] == 0)
        p50, p99 = percentile(lat, 50), percentile(lat, 99)
        fig = '%s: cmd_vel -> mock p50 %.1f ms p99 %.1f ms max %.1f ms, %d of %d delivered, %d zero-speed packets' % (
            name, p50, p99, max(lat) if lat else float('nan'), len(lat), len(ks), stops)
        ok = lat and len(lat) >= 0.9 * len(ks) and p50 <= lim['%s_p50_ms' % name] and p99 <= lim['%s_p99_ms' % name]
        report.add('latency_%s' % name, ok, fig, 'limits (%s): p50 <= %g ms, p99 <= %g ms, >= 90 %% delivered' % (
            limit_name, lim['%s_p50_ms' % name], lim['%s_p99_ms' % name]))
        figures.append('%s p50 %.1f p99 %.1f ms' % (name, p50, p99))
    # The outage: the first zero-speed packet after it began, the last new command before
    # that (the bridge's last cmd_vel: each new one is sent at once), and the first
    # non-zero packet after it ended.
    if 'outage' in phases and 'good_after' in phases:
        # The outage began at the latest when its profile was applied, and the link was
        # back when good_after's was (the switch itself takes some 0.1 s).
        oa, ob = phases['outage'][1], phases['good_after'][1]
        stop = next((r for r in recs if r[0] >= oa - 0.1 and r[1] == 0 and r[2] == 0), None)
        if stop is None:
            report.add('outage_stop', False, 'the robot never got zero speeds after the outage began')
            report.add('outage_resume', False, 'no stop, no resume')
            figures.append('outage: no stop')
        else:
            last_new = None
            for i in range(1, len(recs)):
                if recs[i][0] >= stop[0]:
                    break
                if recs[i][1] != recs[i - 1][1] and recs[i][1] != 0:
                    last_new = recs[i][0]
            after = stop[0] - last_new if last_new is not None else float('nan')
            fig = ('outage: zero speeds %.3f s after the last cmd_vel delivered (%.3f s after the outage was applied; '
                   'the link was out %.2f..%.2f s)' % (after, stop[0] - oa, ob - phases['outage'][0], ob - oa))
            report.add('outage_stop', after <= lim['stop_after_last_s'] and stop[0] < ob, fig,
                       'limit: <= cmd_timeout %.1f s + 0.3 s = %.1f s, during the outage' % (
                           CMD_TIMEOUT, lim['stop_after_last_s']))
            resume = next((r for r in recs if r[0] >= ob and r[1] != 0), None)
            ra = resume[0] - ob if resume else float('nan')
            report.add('outage_resume', resume is not None and ra <= lim['resume_after_outage_s'],
                       'outage: commands reach the robot again %.3f s after the link came back' % ra,
                       'limit: <= %.1f s' % lim['resume_after_outage_s'])
            figures.append('outage stop %.3f s after last cmd_vel, resume %.3f s' % (after, ra))
    else:
        report.add('outage_stop', False, 'the outage did not run')
    alive = []
    if os.path.exists(os.path.join(d, 'alive.txt')):
        with open(os.path.join(d, 'alive.txt')) as f:
            alive = [line.split() for line in f if len(line.split()) == 3]
    dead = [a[0] for a in alive if a[2] != '1']
    report.add('processes_alive', alive and not dead,
               'after the outage: %d of %d processes alive%s' % (len(alive) - len(dead), len(alive),
                                                                 (' (dead: %s)' % ', '.join(dead)) if dead else ''),
               ' '.join('%s=%s' % (a[0], a[2]) for a in alive))
    figures.append('%d/%d alive' % (len(alive) - len(dead), len(alive)))
    if os.path.exists(os.path.join(d, 'exit.txt')):  # how they ended at SIGINT (a figure, not a check)
        with open(os.path.join(d, 'exit.txt')) as f:
            figures.append('exit codes at SIGINT: ' + ', '.join(' '.join(line.split()[::2]) for line in f))
    report.write(xml_path, 'link_test')
    failed = [c[0] for c in report.cases if not c[1]]
    print('link test (%s limits): %s; %s' % (limit_name, '; '.join(figures),
                                             'all %d checks passed' % len(report.cases) if not failed else
                                             'FAILED: ' + ', '.join(failed)))
    for name, ok, figure, detail in report.cases:
        print('  %-4s %s: %s' % ('ok' if ok else 'FAIL', name, figure))
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
