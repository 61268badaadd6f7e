#!/usr/bin/env python3
"""bench/zoom_loss_study's helper.

  zoom_loss_analyze.py diag wait NAME       until the camera driver NAME streams
  zoom_loss_analyze.py diag record SECONDS  the zoom driver's reports, a line each
  zoom_loss_analyze.py analyze DIR          the study's table, from DIR's logs

Losses are gaps in v4l2loopback's sequence numbers (its write counter). v4l2loopback
moves a reader that is more than 2 frames behind to the newest frame, so a reader
loses frames when 3 or more periods (60 ms at 50 fps) pass between two of its
dequeues. A loss is "in a stall" when the stall probe overslept by 20 ms or more
inside that interval.
"""
import sys
import threading
import time

KEYS = ["frames published", "dropped frames", "sequence gaps",
        "last sequence gap: time between its frames (ms)",
        "longest publish of a frame since the last report (ms)"]


def diag(mode, arg):
    import rospy
    from diagnostic_msgs.msg import DiagnosticArray
    rospy.init_node("zoom_loss_diag", anonymous=True, disable_signals=True)
    done = threading.Event()
    name = arg if mode == "wait" else "/front_zoom"

    def on_diag(m):
        for s in m.status:
            kv = dict((x.key, x.value) for x in s.values)
            if name.strip("/") not in s.name or "sequence gaps" not in kv:
                continue
            if mode == "wait":
                if kv.get("state") == "streaming":
                    done.set()
            else:
                print("%.3f %s" % (time.time(), " ".join(kv.get(k, "?").replace(" ", "") for k in KEYS)), flush=True)

    rospy.Subscriber("/diagnostics", DiagnosticArray, on_diag, queue_size=20)
    if mode == "wait":
        if not done.wait(300):
            print("zoom_loss_analyze: %s never streamed" % name, file=sys.stderr)
            return 1
        return 0
    time.sleep(float(arg))
    return 0


def stalls(path):
    out, worst = [], "?"
    for line in open(path):
        f = line.split()
        if f and f[0] == "stall" and len(f) == 3:
            start, late = float(f[1]), float(f[2])
            out.append((start, start + (2.0 + late) / 1e3, late))
        elif f and f[0] == "stall_probe":
            worst = f[-1]
    return out, worst


def in_stall(windows, a, b):
    return any(w[0] < b and w[1] > a for w in windows)


def driver_losses(path, t0, t1):
    """(frames, [(report time, lost since the previous report, the last gap's ms)], publish ms per report)"""
    rec = [line.split() for line in open(path)]
    rec = [r for r in rec if len(r) == 1 + len(KEYS) and t0 - 1.5 <= float(r[0]) <= t1 + 1.5]
    if len(rec) < 2:
        return None, [], []
    losses = []
    for prev, cur in zip(rec, rec[1:]):
        lost = int(cur[2]) - int(prev[2])
        if lost > 0:
            losses.append((float(cur[0]), lost, float(cur[4])))
    return int(rec[-1][1]) - int(rec[0][1]), losses, [float(r[5]) for r in rec]


def probe_losses(path):
    gaps, summary = [], {}
    for line in open(path):
        f = line.split()
        if f and f[0] == "gap":
            t, lost, interval = float(f[1]), int(f[2]), float(f[3])
            gaps.append((t, lost, interval))
        elif f and f[0] == "capture":
            summary = dict(zip(f[1::2], f[2::2]))
    return summary, gaps


def analyze(d):
    print("The zoom camera (1280x720 YUYV at 50 fps) under the load of cameras_four.test")
    print()
    print("| phase | reader of /dev/video0 | s | frames | lost | losses | in a stall | stalls (>= 20 ms) | stalled, ms | worst stall, ms |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    notes = []
    for phase, reader in (("A", "the camera driver (1 Hz reports)"), ("B", "bare dequeue loop")):
        t0 = float(open("%s/t0_%s" % (d, phase)).read())
        t1 = float(open("%s/t1_%s" % (d, phase)).read())
        windows, worst = stalls("%s/stall_%s.txt" % (d, phase))
        if phase == "A":
            frames, losses, publish = driver_losses(d + "/diag_A.txt", t0, t1)
            # a report covers the second before it
            explained = sum(1 for x in losses if in_stall(windows, x[0] - 1.2, x[0]))
            if publish:
                notes.append("A: the driver's longest publish() of a frame per report, ms: median %.1f, max %.1f"
                             % (sorted(publish)[len(publish) // 2], max(publish)))
            for x in losses:
                notes.append("A: %d lost in the second before %.1f s; the last gap's frames were %.0f ms apart"
                             % (x[1], x[0] - t0, x[2]))
        else:
            summary, losses = probe_losses(d + "/probe_B.txt")
            frames = summary.get("frames", "?")
            explained = sum(1 for x in losses if in_stall(windows, x[0] - x[2] / 1e3, x[0]))
            notes.append("B: longest time between two dequeues: %s ms" % summary.get("max_interval_ms", "?"))
            for x in losses:
                notes.append("B: %d lost at %.1f s; %.0f ms between the frames around it" % (x[1], x[0] - t0, x[2]))
        print("| %s | %s | %.0f | %s | %d | %d | %d of %d | %d | %.0f | %s |"
              % (phase, reader, t1 - t0, frames, sum(x[1] for x in losses), len(losses), explained, len(losses),
                 len(windows), sum(w[2] for w in windows), worst))
    print()
    for n in notes:
        print(n)
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "diag":
        sys.exit(diag(sys.argv[2], sys.argv[3]))
    if len(sys.argv) == 3 and sys.argv[1] == "analyze":
        sys.exit(analyze(sys.argv[2]))
    print(__doc__, file=sys.stderr)
    sys.exit(2)
