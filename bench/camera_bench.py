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


def run_case(label, impl, cameras, log):
    """impl: ours | opencv_raw | opencv_bgr"""
    procs = []
    if impl == "ours":
        if len(cameras) == 1:
            name, dev, fmt, w, h, fps = cameras[0]
            procs.append(spawn([os.path.join(BIN, "camera_node"), "__name:=driver", "__ns:=/" + name,
                                "_device:=" + dev, "_pixel_format:=" + fmt, "_width:=%d" % w, "_height:=%d" % h,
                                "_fps:=%d" % fps], log))
        else:
            procs.append(spawn(["roslaunch", os.path.join(ROOT, "launch/cameras.launch")], log))
    else:
        for name, dev, fmt, w, h, fps in cameras:
            procs.append(spawn([os.path.join(BIN, "opencv_camera_baseline"), "__name:=driver", "__ns:=/" + name,
                                "_device:=" + dev, "_pixel_format:=" + fmt, "_width:=%d" % w, "_height:=%d" % h,
                                "_fps:=%d" % fps, "_convert_rgb:=%s" % ("true" if impl == "opencv_bgr" else "false")],
                               log))
    time.sleep(6.0)  # start-up
    pids = [p.pid for p in procs]
    if impl == "ours" and len(cameras) > 1:
        # roslaunch's children: the nodelet manager and the loaders.
        out = subprocess.run(["pgrep", "-f", "__name:=camera_manager"], capture_output=True, text=True).stdout
        pids = [int(x) for x in out.split()]
    idle = cpu_percent(pids, SECONDS)
    topics = ["/%s/image_raw" % c[0] for c in cameras]
    stats = spawn(["rosrun", "nodelet", "nodelet", "standalone", "servosila_engineer/ImageStats",
                   "__name:=bench_stats", "_topics:=[%s]" % ", ".join(topics),
                   "_test_pattern:=%s" % ("false" if impl == "opencv_bgr" else "true"), "_check_every:=0"], log)
    time.sleep(6.0)
    before = dict((t, dict(diag.get("bench_stats: " + t, {}))) for t in topics)
    busy = cpu_percent(pids, SECONDS)
    time.sleep(0.5)
    rows = []
    for (name, dev, fmt, w, h, fps), t in zip(cameras, topics):
        a, b = before[t], diag.get("bench_stats: " + t, {})
        frames = num(b, "frames") - num(a, "frames")
        span = num(b, "last stamp") - num(a, "last stamp")
        rows.append({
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
    return {"label": label, "impl": impl, "idle": idle, "busy": busy, "rows": rows}


def main():
    rospy.init_node("camera_bench", anonymous=True, disable_signals=True)
    rospy.Subscriber("/diagnostics", DiagnosticArray, on_diag)
    log = open(os.path.join(os.environ.get("SERVOSILA_GUEST_OUT", "/tmp"), "camera_bench.log"), "w")
    producers = [spawn([os.path.join(BIN, "v4l2_test_producer"), "--device", dev, "--format", fmt, "--width", str(w),
                        "--height", str(h), "--fps", str(fps)], log) for _, dev, fmt, w, h, fps in CAMERAS]
    time.sleep(2.0)
    results = []
    try:
        one = [CAMERAS[1]]
        for impl in ("ours", "opencv_raw", "opencv_bgr"):
            print("bench: 1 camera, %s ..." % impl, flush=True)
            results.append(run_case("1 camera", impl, one, log))
        for impl in ("ours", "opencv_raw", "opencv_bgr"):
            print("bench: 4 cameras, %s ..." % impl, flush=True)
            results.append(run_case("4 cameras", impl, CAMERAS, log))
    finally:
        stop(producers)
    names = {"ours": "servosila_engineer", "opencv_raw": "OpenCV baseline (raw)", "opencv_bgr": "OpenCV baseline (bgr8)"}
    print()
    print("| case | driver | CPU, 0 subscribers | CPU, 1 subscriber | rate (fps) | latency p50 / p99 (ms) | missing | repeated |")
    print("|---|---|---|---|---|---|---|---|")
    for r in results:
        rate = " / ".join("%.1f" % x["rate"] for x in r["rows"])
        lat = " / ".join("%.1f / %.1f" % (x["p50"], x["p99"]) for x in r["rows"][:1])
        miss = sum(x["missing"] for x in r["rows"])
        rep = sum(x["repeated"] for x in r["rows"])
        frames = sum(x["frames"] for x in r["rows"])
        fmt = lambda v: "n/a" if v != v else "%d of %d" % (v, frames + (0 if v != v else v))
        print("| %s | %s | %.1f %% | %.1f %% | %s | %s | %s | %s |" % (
            r["label"], names[r["impl"]], r["idle"], r["busy"], rate, lat, fmt(miss),
            "n/a" if rep != rep else "%d" % rep))
    print()
    by = dict(((r["label"], r["impl"]), r) for r in results)
    for label in ("1 camera", "4 cameras"):
        o, b = by[(label, "ours")], by[(label, "opencv_bgr")]
        print("ratio ours/baseline(bgr8), %s: CPU 0 subscribers %.3f, 1 subscriber %.2f" % (
            label, o["idle"] / b["idle"] if b["idle"] > 0 else float("nan"),
            o["busy"] / b["busy"] if b["busy"] > 0 else float("nan")))
    print("(latency: stamp to receipt; the baseline stamps at publish, ours at capture.)")


if __name__ == "__main__":
    sys.exit(main())
