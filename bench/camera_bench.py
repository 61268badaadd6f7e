#!/usr/bin/env python3
"""The camera benchmark, run inside the V4L2 test machine (bench/camera_bench starts
it there): our camera driver against an OpenCV-capture baseline
(bench/opencv_camera_baseline.cpp), on the same v4l2loopback devices fed by
v4l2_test_producer at the configured formats, one run, side by side.

Per case: the driver's CPU (% of one core, from /proc: user + system time of its
processes) with 0 and with 1 subscriber; with the subscriber (an ImageStats nodelet
in a process of its own, as any subscriber): frame rate, stamp-to-receipt latency
p50/p99, frames missing from the producer's counter and frames received twice.
"""
import os
import subprocess
import sys
import time

import rospy
from diagnostic_msgs.msg import DiagnosticArray

WS = os.environ["SERVOSILA_WS"]
BIN = os.path.join(WS, "devel/lib/servosila_engineer")
ROOT = os.environ["SERVOSILA_ROOT"]
SECONDS = float(os.environ.get("SERVOSILA_BENCH_SECONDS", "8"))
HZ = os.sysconf("SC_CLK_TCK")
NODELET = "/usr/lib/nodelet/nodelet"

# name, device, FourCC, width, height, fps: config/cameras.yaml
CAMERAS = [
    ("front_zoom", "/dev/video0", "YUYV", 1280, 720, 50),
    ("stereo/left", "/dev/video1", "GRBG", 744, 480, 30),
    ("stereo/right", "/dev/video2", "GRBG", 744, 480, 30),
    ("rear", "/dev/video3", "GRBG", 744, 480, 30),
]

diag = {}


def on_diag(msg):
    for s in msg.status:
        diag[s.name] = dict((kv.key, kv.value) for kv in s.values)


def cpu_seconds(pids):
    total = 0.0
    for pid in pids:
        try:
            with open("/proc/%d/stat" % pid) as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / HZ
        except OSError:
            pass
    return total


def cpu_percent(pids, seconds):
    c0, t0 = cpu_seconds(pids), time.monotonic()
    time.sleep(seconds)
    return 100.0 * (cpu_seconds(pids) - c0) / (time.monotonic() - t0)


def wait_for(cond, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.1)
    print("bench: timed out waiting", flush=True)
    return False


def diag_name(camera):
    return camera + "/driver: capture"


def spawn(args, log):
    return subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT)


def stop(procs):
    for p in procs:
        p.terminate()
    for p in procs:
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def num(d, k):
    try:
        return float(d.get(k, "nan"))
    except ValueError:
        return float("nan")


def run_case(label, impl, cameras, log, in_manager=False):
    """impl: ours | opencv_raw | opencv_bgr; in_manager: the subscriber is a nodelet
    in the cameras' manager (ours, 4 cameras) rather than a process of its own."""
    diag.clear()  # nothing from the previous case
    procs = []
    if impl == "ours":
        if len(cameras) == 1:
            name, dev, fmt, w, h, fps = cameras[0]
            procs.append(spawn([os.path.join(BIN, "camera_node"), "__name:=driver", "__ns:=/" + name,
                                "_device:=" + dev, "_pixel_format:=" + fmt, "_width:=%d" % w, "_height:=%d" % h,
                                "_fps:=%d" % fps], log))
        else:
            procs.append(spawn(["roslaunch", os.path.join(ROOT, "bench/cameras_bench.launch")], log))
    else:
        for name, dev, fmt, w, h, fps in cameras:
            procs.append(spawn([os.path.join(BIN, "opencv_camera_baseline"), "__name:=driver", "__ns:=/" + name,
                                "_device:=" + dev, "_pixel_format:=" + fmt, "_width:=%d" % w, "_height:=%d" % h,
                                "_fps:=%d" % fps, "_convert_rgb:=%s" % ("true" if impl == "opencv_bgr" else "false")],
                               log))
    if impl == "ours":
        # Up when every camera reports (roslaunch under emulation takes a while).
        wait_for(lambda: all(diag_name(c[0]) in diag for c in cameras), 120.0)
        time.sleep(2.0)
    else:
        # Started when each baseline has either advertised its topic or given up.
        def settled():
            advertised = [t for t, _ in rospy.get_published_topics()]
            return all(p.poll() is not None or "/%s/image_raw" % c[0] in advertised for c, p in zip(cameras, procs))
        wait_for(settled, 120.0)
        time.sleep(2.0)
    failed = [c[0] for c, p in zip(cameras, procs) if p.poll() is not None] if impl != "ours" else []
    pids = [p.pid for p in procs if p.poll() is None]
    if impl == "ours" and len(cameras) > 1:
        # roslaunch's children: the nodelet manager and the loaders.
        out = subprocess.run(["pgrep", "-f", "__name:=camera_manager"], capture_output=True, text=True).stdout
        pids = [int(x) for x in out.split()]
    idle = cpu_percent(pids, SECONDS)
    topics = ["/%s/image_raw" % c[0] for c in cameras]
    # (roscpp reads _name:=value arguments as scalars only: the list goes in first)
    rospy.set_param("/bench_stats/topics", topics)
    stats = spawn([NODELET] + (["load", "servosila_engineer/ImageStats", "/camera_manager"] if in_manager else
                               ["standalone", "servosila_engineer/ImageStats"]) + [
                   "__name:=bench_stats", "_test_pattern:=%s" % ("false" if impl == "opencv_bgr" else "true"),
                   "_check_every:=0"], log)
    # Measured from when every topic has frames (the subscriber has connected).
    live = ["/%s/image_raw" % c[0] for c in cameras if c[0] not in failed]
    wait_for(lambda: all(num(diag.get("bench_stats: " + t, {}), "frames") > 10 for t in live), 120.0)
    time.sleep(2.0)
    before = dict((t, dict(diag.get("bench_stats: " + t, {}))) for t in topics)
    busy = cpu_percent(pids, SECONDS)
    time.sleep(0.5)
    rows = []
    for (name, dev, fmt, w, h, fps), t in zip(cameras, topics):
        a, b = before[t], diag.get("bench_stats: " + t, {})
        frames = num(b, "frames") - num(a, "frames")
        span = num(b, "last stamp") - num(a, "last stamp")
        rows.append({
            "opened": name not in failed,
            "camera": name, "format": "%s %dx%d@%d" % (fmt, w, h, fps),
            "rate": frames / span if span > 0 else 0.0,
            "p50": num(b, "latency p50 (ms)"), "p99": num(b, "latency p99 (ms)"),
            "missing": num(b, "missing") - num(a, "missing") if impl != "opencv_bgr" else float("nan"),
            "repeated": num(b, "repeated") - num(a, "repeated") if impl != "opencv_bgr" else float("nan"),
            "frames": frames,
        })
    stop([stats])
    stop(procs)
    time.sleep(2.0)
    return {"label": label, "impl": impl, "idle": idle, "busy": busy, "rows": rows, "failed": failed,
            "subscriber": "in the manager" if in_manager else "own process"}


def main():
    rospy.init_node("camera_bench", anonymous=True, disable_signals=True)
    rospy.Subscriber("/diagnostics", DiagnosticArray, on_diag)
    log = open(os.path.join(os.environ.get("SERVOSILA_GUEST_OUT", "/tmp"), "camera_bench.log"), "w")
    results = []
    # 1: one camera in a format both take (OpenCV's V4L2 backend did not open GRBG).
    one = [("front_zoom", "/dev/video0", "YUYV", 640, 480, 30)]
    producers = [spawn([os.path.join(BIN, "v4l2_test_producer"), "--device", dev, "--format", fmt, "--width", str(w),
                        "--height", str(h), "--fps", str(fps)], log) for _, dev, fmt, w, h, fps in one]
    time.sleep(2.0)
    try:
        for impl in ("ours", "opencv_raw", "opencv_bgr"):
            print("bench: 1 camera, %s ..." % impl, flush=True)
            results.append(run_case("1 camera, YUYV 640x480@30", impl, one, log))
    finally:
        stop(producers)
    time.sleep(2.0)
    # 2: the four cameras at their configured formats.
    producers = [spawn([os.path.join(BIN, "v4l2_test_producer"), "--device", dev, "--format", fmt, "--width", str(w),
                        "--height", str(h), "--fps", str(fps)], log) for _, dev, fmt, w, h, fps in CAMERAS]
    time.sleep(2.0)
    try:
        print("bench: 4 cameras, ours ...", flush=True)
        results.append(run_case("4 cameras, configured", "ours", CAMERAS, log, in_manager=True))
        print("bench: 4 cameras, opencv_bgr ...", flush=True)
        results.append(run_case("4 cameras, configured", "opencv_bgr", CAMERAS, log))
    finally:
        stop(producers)
    names = {"ours": "servosila_engineer", "opencv_raw": "OpenCV baseline, raw",
             "opencv_bgr": "OpenCV baseline, bgr8"}
    print()
    print("| case | driver | subscriber | CPU, 0 subscribers | CPU, 1 subscriber | camera | rate (fps) "
          "| latency p50 / p99 (ms) | missing | repeated |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in results:
        for i, x in enumerate(r["rows"]):
            head = ("| %s | %s | %s | %.1f %% | %.1f %% " % (r["label"], names[r["impl"]], r["subscriber"], r["idle"],
                                                           r["busy"]) if i == 0 else "| | | | | ")
            if not x["opened"]:
                print(head + "| %s | did not open | | | |" % x["camera"])
                continue
            miss = "n/a" if x["missing"] != x["missing"] else "%d of %d" % (x["missing"], x["missing"] + x["frames"])
            rep = "n/a" if x["repeated"] != x["repeated"] else "%d" % x["repeated"]
            print(head + "| %s | %.1f | %.1f / %.1f | %s | %s |" % (x["camera"], x["rate"], x["p50"], x["p99"], miss,
                                                                    rep))
    print()
    by = dict(((r["label"], r["impl"]), r) for r in results)
    label = "1 camera, YUYV 640x480@30"
    o = by[(label, "ours")]
    for impl in ("opencv_raw", "opencv_bgr"):
        b = by[(label, impl)]
        print("ratio ours / %s, %s: CPU with 0 subscribers %s, with 1 subscriber %s" % (
            names[impl], label, "%.3f" % (o["idle"] / b["idle"]) if b["idle"] > 0 else "n/a",
            "%.2f" % (o["busy"] / b["busy"]) if b["busy"] > 0 else "n/a"))
    print("CPU: %% of one core (user + system) of the driver's processes over %.0f s windows." % SECONDS)
    print("latency: header stamp to receipt by a subscriber process; ours stamps at capture,")
    print("the baseline at publish, so its figure leaves out the time a frame waits in it.")


if __name__ == "__main__":
    sys.exit(main())
