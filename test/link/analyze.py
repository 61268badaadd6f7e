#!/usr/bin/env python3
"""Figures and checks of the link test (test/link/run_link_test) from its logs.

  analyze.py DIR XML

DIR holds cmd_vel.csv (link_probe: index, publish time, linear.x), mock.csv and mock_tcp.csv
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
import re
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
        # while video fills the link: p99 <= the profile's largest delay + 50 ms
        'good_p50_ms': 12, 'good_p99_ms': 7 + 50,
        'poor_p50_ms': 45, 'poor_p99_ms': 40 + 50,
        'stop_after_last_s': CMD_TIMEOUT + 0.3,  # the brief's limit, the same everywhere
        'resume_after_outage_s': 3.0,
        'video_fps_fraction': 0.9,  # of each stream's max_fps
        'video_resume_s': 3.0,  # after the link is back
        'video_bitrate_fraction': 0.85,  # of the link's rate, all streams together
        'exclude_stalls': False,  # a real machine's stalls count against the link
        'rtx_each_stream': True,  # every stream got packets back by retransmission
        'video_fps_floor_fraction': 0.9,  # over the whole phase (the same as above here)
    },
    # Under TCG (about 10x slower CPU) the bridge's and the probe's callbacks, the
    # encoders and the decoders all run slower: + 15 ms at p50 and + 60 ms at p99 for
    # cmd_vel; the video's own allowances (smaller frames, lower rates) are in
    # test/link/cameras_guest.yaml. The outage and video limits stay.
    'guest': {
        'clear_p50_ms': 20, 'clear_p99_ms': 80,
        'good_p50_ms': 27, 'good_p99_ms': 7 + 50 + 60,
        'poor_p50_ms': 60, 'poor_p99_ms': 40 + 50 + 60,
        'stop_after_last_s': CMD_TIMEOUT + 0.3,
        'resume_after_outage_s': 3.0,
        'video_fps_fraction': 0.9,
        'video_resume_s': 3.0,
        'video_bitrate_fraction': 0.85,
        # A command whose way to the mock overlapped a moment when the guest gave no
        # CPU to a runnable process for 100 ms (the stall probe, stalls.txt: a stall of
        # the whole emulator, or both emulated cores busy) says nothing about the
        # link: it is left out of the latency checks and counted in their figure.
        # Seen: a 0.8 s stall of every process at once, cmd_vel p99 334 ms over UDPROS
        # and 383 ms over TCP in the same seconds, video latency 1.6 s; and, with the
        # probe, 40 wake-ups 120-219 ms late in a run (34 of 630 commands left out).
        'exclude_stalls': True,
        # The video's fps is taken over the time the guest ran (the stalled time left
        # out: the cameras' producers run in the guest too, and stop with it), with a
        # floor of 75 % of max_fps over the whole phase.
        # Retransmission: every stream asked for packets again, and packets came back
        # in time on at least one; seen in a CI-style run (2026-12-16) with 80 commands
        # left out for stalls in the poor phase: one stream asked 32 times and got 0
        # back in time, the others 41-51, and one stream at 2.6 fps over the whole phase.
        'rtx_each_stream': False,
        'video_fps_floor_fraction': 0.75,
    },
}
LINK_RATE = {'good': 20e6, 'poor': 6e6}  # bit/s, as scripts/link-emulator's profiles
CAMERAS = ['front_zoom', 'stereo/left', 'stereo/right', 'rear']  # link_probe's topic order


def limits():
    strict = os.environ.get('SERVOSILA_STRICT_LIMITS') == '1'
    name = os.environ.get('LINK_TEST_LIMITS') or (
        'guest' if os.environ.get('SERVOSILA_IN_GUEST') == '1' and not strict else 'strict')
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


def records(path):
    """The mock's records: time, commanded units (-AXIS[1] with the default inversion), AXIS[0]."""
    recs = [(r[0], -r[3], r[2]) for r in read_csv(path) if len(r) >= 4]
    recs.sort()
    return recs


def deliveries(cmds, recs):
    """Each command's first control packet at the mock: the first record at or after its
    publish time whose linear units are within 30 of its own (neighbours are 144 apart)."""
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
    return delivered


def camera_settings(d):
    """max_fps of each stream, from the cameras' YAML the run used."""
    import yaml
    path = open(os.path.join(d, 'cameras_yaml.txt')).read().strip()
    cfg = yaml.safe_load(open(path))
    out = []
    for cam in CAMERAS:
        c = cfg
        for k in cam.split('/'):
            c = c[k]
        out.append((c['streamer'].get('max_fps', 0) or c['driver']['fps'], c['driver']['fps']))
    return out


def stalled_seconds(stalls, a, b):
    """How long the guest gave no CPU within [a, b): each stall is the probe's 50 ms
    sleep that woke late, so its stalled part is its length less the 50 ms."""
    total = 0.0
    for sa, sb in stalls:
        overlap = min(sb, b) - max(sa, a)
        if overlap > 0:
            total += max(0.0, min(overlap, (sb - sa) - 0.05))
    return total


def video_fps_check(name, a, b, frames, settings, stalls, lim, limit_name, report, figures):
    """Decoded fps, frame numbers and capture-to-received latency of each stream
    within [a, b) of phase name."""
    lines, ok = [], True
    ran = (b - a) - (stalled_seconds(stalls, a, b) if lim['exclude_stalls'] else 0.0)
    for i, cam in enumerate(CAMERAS):
        fs = [f for f in frames if int(f[0]) == i and a <= f[2] < b]
        fps_all = len(fs) / (b - a)
        fps = len(fs) / max(ran, 1e-3)
        numbers = [int(f[3]) for f in fs if f[3] >= 0]
        backwards = sum(1 for x, y in zip(numbers, numbers[1:]) if y < x)
        # the same number twice: the camera delivered one frame twice (v4l2loopback's
        # reader can see a slot again); a figure, not a failure of the link
        repeated = sum(1 for x, y in zip(numbers, numbers[1:]) if y == x)
        # header.stamp in the order the frames arrived: each later than the one before
        # (stream_client drops a damaged frame and a stamp not after the last, and
        # counts both in its summary line); no allowance
        stamps = [f[1] for f in fs]
        stamps_back = sum(1 for x, y in zip(stamps, stamps[1:]) if y <= x)
        lat = [(f[2] - f[1]) * 1000.0 for f in fs]
        want = lim['video_fps_fraction'] * settings[i][0]
        # Under the guest's limits also a floor over the whole phase, stalls and all,
        # so that a stream losing a quarter of its frames still fails.
        floor = lim['video_fps_floor_fraction'] * settings[i][0]
        good = (fps >= want and fps_all >= floor and backwards == 0 and stamps_back == 0 and
                len(numbers) >= 0.5 * len(fs) > 0)
        ok = ok and good
        over = ' (%.1f over the whole phase, >= %.1f)' % (fps_all, floor) if ran < (b - a) - 1e-9 else ''
        lines.append('%s %.1f fps (>= %.1f)%s, %d of %d numbers read, %d backwards, %d repeated, %d stamps backwards, '
                     'latency p50 %.0f p99 %.0f ms' % (cam, fps, want, over, len(numbers), len(fs), backwards, repeated,
                                                       stamps_back, percentile(lat, 50), percentile(lat, 99)))
    if ran < (b - a) - 1e-9:
        lines.append('fps over the %.1f s of %.1f s the guest ran (stalls left out)' % (ran, b - a))
    report.add('video_%s' % name, ok, '%s: ' % name + '; '.join(lines),
               'limits (%s): >= %.0f %% of max_fps, frame numbers and header.stamp increasing (0 backwards), '
               'at least half readable' % (
                   limit_name, 100 * lim['video_fps_fraction']))
    figures.append('video %s: ' % name + ', '.join(l.split(',')[0] for l in lines))


def bitrate_check(name, a, b, net, lim, report, figures):
    """Bitrate into the operator's side within [a, b]: what the streams (and RTSP, RTCP,
    ROS) use of the link."""
    ns = [r for r in net if a <= r[0] <= b]
    if len(ns) >= 2:
        bps = 8.0 * (ns[-1][1] - ns[0][1]) / (ns[-1][0] - ns[0][0])
        cap = lim['video_bitrate_fraction'] * LINK_RATE[name]
        report.add('bitrate_%s' % name, bps <= cap,
                   '%s: %.2f Mbit/s received by the operator (%.0f %% of the link\'s %.0f Mbit/s)' % (
                       name, bps / 1e6, 100 * bps / LINK_RATE[name], LINK_RATE[name] / 1e6),
                   'limit: <= %.0f %% of the link rate' % (100 * lim['video_bitrate_fraction']))
        figures.append('%s %.2f Mbit/s' % (name, bps / 1e6))
    else:
        report.add('bitrate_%s' % name, False, 'no byte counts of the operator\'s interface in %s' % name)


def video_resume_check(ob, frames, lim, report, figures):
    """Each stream's first frame captured after the link came back at ob."""
    lines, ok = [], True
    for i, cam in enumerate(CAMERAS):
        first = next((f for f in frames if int(f[0]) == i and f[2] >= ob and f[1] >= ob - 0.2), None)
        dt = first[2] - ob if first else float('nan')
        ok = ok and first is not None and dt <= lim['video_resume_s']
        lines.append('%s %.2f s' % (cam, dt))
    report.add('video_resume', ok, 'first frame captured after the link came back: ' + ', '.join(lines),
               'limit: <= %.1f s' % lim['video_resume_s'])
    figures.append('video resume ' + ', '.join(lines))


def stream_summary(path):
    """The last summary line of a stream_client's log: frames, reconnects, profile, lost,
    asked for again, back in time, frames dropped as damaged and as stamp backwards
    (None in a log of a version without them); None without one."""
    summary = None
    if os.path.exists(path):
        with open(path, errors='replace') as f:
            for line in f:
                m = re.search(r'summary: (\d+) frames, (\d+) reconnects, (RTP/AVPF?), RTP packets lost (\d+), '
                              r'retransmissions asked for (\d+), in time (\d+)'
                              r'(?:, frames dropped: (\d+) damaged, (\d+) backwards)?', line)
                if m:
                    summary = m.groups()
    return summary


def retransmission_check(d, lim, report, figures):
    """Retransmission: each stream_client's summary line at its end (the whole run)."""
    lines, ok, total_in_time = [], True, 0
    for cam in CAMERAS:
        path = os.path.join(d, 'stream_client_%s.log' % cam.replace('/', '_'))
        summary = stream_summary(path)
        if summary is None:
            ok = False
            lines.append('%s: no summary in %s' % (cam, os.path.basename(path)))
            continue
        frames_n, reconnects, profile, lost, asked, in_time, damaged, dropped_back = summary
        total_in_time += int(in_time)
        ok = ok and profile == 'RTP/AVPF' and int(asked) > 0 and (int(in_time) > 0 or not lim['rtx_each_stream'])
        lines.append('%s %s, %s asked for again, %s back in time, %s lost for good, frames dropped: %s damaged, %s '
                     'stamp backwards' % (cam, profile, asked, in_time, lost, damaged or '?', dropped_back or '?'))
    ok = ok and total_in_time > 0
    report.add('video_retransmission', ok, 'RTP over the whole run: ' + '; '.join(lines),
               'each stream negotiated RTP/AVPF and asked for lost packets again, and %s got packets back in time'
               % ('each' if lim['rtx_each_stream'] else 'at least one'))
    figures.append('retransmission ' + ', '.join(l.split(',')[1].strip() if ',' in l else l for l in lines))


def video_checks(d, phases, lim, limit_name, report, figures, stalls=()):
    """Decoded fps and frame numbers per stream, capture-to-received latency, the
    operator's received bitrate, resume after the outage, and the raw-topic baseline."""
    try:
        settings = camera_settings(d)
    except Exception as e:  # noqa: BLE001 (a missing file is a failed run, said so)
        report.add('video', False, 'no camera settings: %s' % e)
        return
    frames = [r for r in read_csv(os.path.join(d, 'video.csv')) if len(r) >= 5]  # cam, stamp, recv, number, bytes
    net = [r for r in read_csv(os.path.join(d, 'net.csv')) if len(r) >= 3]  # t, rx, tx
    for name in ('good', 'poor'):
        if name not in phases:
            report.add('video_%s' % name, False, 'phase %s did not run' % name)
            continue
        _, a, b = phases[name]
        a, b = a + 1.0, b - 0.5
        video_fps_check(name, a, b, frames, settings, stalls, lim, limit_name, report, figures)
        bitrate_check(name, a, b, net, lim, report, figures)
    if 'good_after' in phases:
        video_resume_check(phases['good_after'][1], frames, lim, report, figures)
    retransmission_check(d, lim, report, figures)
    if 'raw' in phases:
        _, a, b = phases['raw']
        raw = [r for r in read_csv(os.path.join(d, 'raw.csv')) if len(r) >= 3 and a + 1.0 <= r[0] < b]
        fps = len(raw) / (b - a - 1.0)
        figures.append('raw /front_zoom/image_raw over the good link: %.1f of %g fps arrive' % (fps, settings[0][1]))


def cpu_figures(d, figures):
    """Each process's share of one core per phase, from run_link_test's cpu.txt
    snapshots (a figure for finding where the guest's CPU goes, not a check)."""
    path = os.path.join(d, 'cpu.txt')
    if not os.path.exists(path):
        return []
    snaps = {}  # name -> (wall s, {pid: (comm, ticks)})
    with open(path, errors='replace') as f:
        for line in f:
            v = line.split()
            if len(v) < 6:
                continue
            name, t, pid, ut, st = v[0], int(v[1]) / 1e6, v[2], int(v[-2]), int(v[-1])
            comm = ' '.join(v[3:-2])
            snaps.setdefault(name, [t, {}])[1][pid] = (comm, ut + st)
    out = []
    hz = os.sysconf('SC_CLK_TCK')
    for a, b in (('start', 'clear'), ('clear', 'good'), ('good', 'poor')):
        if a not in snaps or b not in snaps:
            continue
        ta, pa = snaps[a]
        tb, pb = snaps[b]
        by = {}
        for pid, (comm, ticks) in pb.items():
            used = ticks - pa.get(pid, (comm, 0))[1]
            by[comm] = by.get(comm, 0) + used
        wall = max(1e-3, tb - ta)
        total = 100.0 * sum(by.values()) / hz / wall
        top = sorted(by.items(), key=lambda kv: -kv[1])[:6]
        out.append('CPU in %s: %.0f %% of one core in all; %s' % (
            b, total, ', '.join('%s %.0f %%' % (c, 100.0 * t / hz / wall) for c, t in top)))
    return out


def read_stalls(path):
    """The stall probe's (before, after) wake-ups more than 100 ms late, in s."""
    out = []
    if os.path.exists(path):
        with open(path) as f:
            for line in f:
                v = line.split()
                if len(v) == 2:
                    out.append((int(v[0]) / 1e6, int(v[1]) / 1e6))
    return out


def stall_figure(stalls, phases, lim, figures):
    """The machine's stalls from the start of the first phase on, with their figure."""
    in_run = [(sa, sb) for sa, sb in stalls if phases and min(p[0] for p in phases.values()) <= sa]
    figures.append('machine stalls (a wake-up > 100 ms late): %d, longest %.0f ms%s' % (
        len(in_run), max([1000.0 * (sb - sa) for sa, sb in in_run] or [0.0]),
        ' (commands they overlapped are left out of the latency checks)' if lim['exclude_stalls'] else ''))
    return in_run


def latency_checks(cmds, phases, recs, recs_tcp, stalls, lim, limit_name, report, figures):
    """cmd_vel -> control packet at the mock over UDPROS and over TCP, per phase."""
    delivered = deliveries(cmds, recs)
    delivered_tcp = deliveries(cmds, recs_tcp)
    t_of = {int(k): t for k, t, v in cmds}
    for name in ('clear', 'good', 'poor'):
        if name not in phases:
            report.add('latency_%s' % name, False, 'phase %s did not run' % name)
            continue
        _, a, b = phases[name]
        ks = [int(k) for k, t, v in cmds if a + 1.0 <= t < b - 0.5]  # 1 s to settle after a switch
        # Commands whose way to the mock (publish -> receive, or 1 s if never received)
        # overlapped a stall of the machine itself: left out under the guest's limits.
        def stalled(k):
            t0 = t_of[k]
            t1 = t0 + max(delivered.get(k, 1.0), delivered_tcp.get(k, 0.0))
            return any(sa < t1 and sb > t0 for sa, sb in stalls)
        out_k = [k for k in ks if stalled(k)] if lim['exclude_stalls'] else []
        ks = [k for k in ks if k not in set(out_k)]
        lat = [delivered[k] * 1000.0 for k in ks if k in delivered]
        lat_tcp = [delivered_tcp[k] * 1000.0 for k in ks if k in delivered_tcp]
        stops = sum(1 for r in recs if a <= r[0] < b and r[1] == 0 and r[2] == 0)
        stops_tcp = sum(1 for r in recs_tcp if a <= r[0] < b and r[1] == 0 and r[2] == 0)
        p50, p99 = percentile(lat, 50), percentile(lat, 99)
        fig = ('%s: cmd_vel -> mock over UDPROS p50 %.1f ms p99 %.1f ms max %.1f ms, %d of %d delivered, %d zero-speed '
               'packets; over TCP (side by side) p50 %.1f p99 %.1f max %.1f ms, %d delivered, %d zero-speed packets; '
               '%d commands left out (a machine stall overlapped them)') % (
            name, p50, p99, max(lat) if lat else float('nan'), len(lat), len(ks), stops, percentile(lat_tcp, 50),
            percentile(lat_tcp, 99), max(lat_tcp) if lat_tcp else float('nan'), len(lat_tcp), stops_tcp, len(out_k))
        ok = lat and len(lat) >= 0.9 * len(ks) and p50 <= lim['%s_p50_ms' % name] and p99 <= lim['%s_p99_ms' % name]
        report.add('latency_%s' % name, ok, fig, 'limits (%s): p50 <= %g ms, p99 <= %g ms, >= 90 %% delivered' % (
            limit_name, lim['%s_p50_ms' % name], lim['%s_p99_ms' % name]))
        figures.append('%s p50 %.1f p99 %.1f ms (TCP p99 %.1f)' % (name, p50, p99, percentile(lat_tcp, 99)))


def outage_checks(phases, recs, lim, report, figures):
    """The outage: the first zero-speed packet after it began, the last new command before
    that (the bridge's last cmd_vel: each new one is sent at once), and the first
    non-zero packet after it ended."""
    if 'outage' not in phases or 'good_after' not in phases:
        report.add('outage_stop', False, 'the outage did not run')
        return
    # The outage began at the latest when its profile was applied, and the link was
    # back when good_after's was (the switch itself takes some 0.1 s).
    oa, ob = phases['outage'][1], phases['good_after'][1]
    stop = next((r for r in recs if r[0] >= oa - 0.1 and r[1] == 0 and r[2] == 0), None)
    if stop is None:
        report.add('outage_stop', False, 'the robot never got zero speeds after the outage began')
        report.add('outage_resume', False, 'no stop, no resume')
        figures.append('outage: no stop')
        return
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


def process_checks(d, report, figures):
    """Which processes were alive after the outage (alive.txt), and how they ended (exit.txt)."""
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


def print_report(limit_name, report, figures, cpu_lines):
    """The line of figures, one line per check and the CPU figures; the exit status."""
    failed = [c[0] for c in report.cases if not c[1]]
    print('link test (%s limits): %s; %s' % (limit_name, '; '.join(figures),
                                             'all %d checks passed' % len(report.cases) if not failed else
                                             'FAILED: ' + ', '.join(failed)))
    for name, ok, figure, detail in report.cases:
        print('  %-4s %s: %s' % ('ok' if ok else 'FAIL', name, figure))
    for line in cpu_lines:
        print('  ' + line)
    return 1 if failed else 0


def main():
    d, xml_path = sys.argv[1], sys.argv[2]
    limit_name, lim = limits()
    report = Report()
    cmds = read_csv(os.path.join(d, 'cmd_vel.csv'))  # k, t, v
    phases = read_phases(os.path.join(d, 'phases.txt'))
    recs = records(os.path.join(d, 'mock.csv'))
    recs_tcp = records(os.path.join(d, 'mock_tcp.csv'))
    figures = []
    stalls = read_stalls(os.path.join(d, 'stalls.txt'))
    in_run = stall_figure(stalls, phases, lim, figures)
    latency_checks(cmds, phases, recs, recs_tcp, stalls, lim, limit_name, report, figures)
    outage_checks(phases, recs, lim, report, figures)
    video_checks(d, phases, lim, limit_name, report, figures, in_run)
    process_checks(d, report, figures)
    cpu_lines = cpu_figures(d, figures)
    report.write(xml_path, 'link_test')
    return print_report(limit_name, report, figures, cpu_lines)


if __name__ == '__main__':
    sys.exit(main())
