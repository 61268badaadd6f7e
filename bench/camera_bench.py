#!/usr/bin/env python3
"""The camera benchmark, run inside the V4L2 test machine (bench/camera_bench starts
it there), one run, side by side:

1. one camera on vivid (YUYV 640x480@30; vivid takes USERPTR): our driver zero-copy
   and in its mmap + copy fallback, the OpenCV-capture baseline
   (bench/opencv_camera_baseline.cpp), a sleeping process and an empty nodelet
   manager (roscpp's own floor). Per case: CPU idle, CPU subscribed by a process of
   its own and (ours) by a nodelet in the camera's manager, bytes copied per frame
   (counted by each driver's code), rate, latency p50/p99, frames missing;
2. the four cameras on four vivid devices in one manager with an in-process
   subscriber, zero-copy against mmap + copy;
3. v4l2loopback fed by v4l2_test_producer (no USERPTR, so our driver copies once):
   one camera against the baseline, and the four cameras at the configured formats.

CPU is % of one core (user + system time from /proc) of the driver's process.
"""

import json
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


def thread_sample(pid):
    """(user s, system s, {tid: wakeups}, {tid: CPU s} of the capture threads) of a
    process, or None once it is gone: CPU from the process, wakeups (voluntary context
    switches: each is a sleep that ended) per thread, the capture threads being those
    the driver names "cap <camera>"."""
    try:
        with open("/proc/%d/stat" % pid) as f:
            fields = f.read().rsplit(")", 1)[1].split()
        user, system = int(fields[11]) / HZ, int(fields[12]) / HZ
        tids = os.listdir("/proc/%d/task" % pid)
    except OSError:
        return None
    wakeups, capture = {}, {}
    for tid in tids:
        base = "/proc/%d/task/%s/" % (pid, tid)
        try:
            with open(base + "status") as f:
                for line in f:
                    if line.startswith("voluntary_ctxt_switches"):
                        wakeups[tid] = int(line.split()[1])
            with open(base + "comm") as f:
                named = f.read().startswith("cap ")
            if named:
                with open(base + "stat") as f:
                    t = f.read().rsplit(")", 1)[1].split()
                capture[tid] = (int(t[11]) + int(t[12])) / HZ
        except OSError:
            pass
    return user, system, wakeups, capture


NAN = float("nan")


def measure(pid, seconds):
    """CPU of one process over a window, % of one core: total, user, system, the capture
    threads' share, and wakeups per second of its threads (those alive at both ends of
    the window). NaN throughout if the process was gone at either end."""
    a, t0 = thread_sample(pid), time.monotonic()
    time.sleep(seconds)
    b = thread_sample(pid)
    dt = time.monotonic() - t0
    if a is None or b is None:
        print("bench: process %d ended during a measuring window" % pid, flush=True)
        return {"cpu": NAN, "user": NAN, "system": NAN, "wakeups": NAN, "capture": NAN}

    def delta(x, y):
        return sum(y[t] - x[t] for t in y if t in x)

    user, system = 100.0 * (b[0] - a[0]) / dt, 100.0 * (b[1] - a[1]) / dt
    return {"cpu": user + system, "user": user, "system": system, "wakeups": delta(a[2], b[2]) / dt,
            "capture": 100.0 * delta(a[3], b[3]) / dt}


def missing_of(x):
    """ "M of N" frames, or n/a where either count is unknown (NaN)."""
    m, f = x["missing"], x["frames"]
    return "n/a" if m != m or f != f else "%d of %d" % (m, m + f)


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


def find_diag(camera):
    for k, v in diag.items():
        if k.endswith(camera + "/driver: capture"):
            return v
    return {}


VIVID = ("front_zoom", "/dev/video4", "YUYV", 640, 480, 30)


def run_vivid_case(impl, io_method, log):
    """One camera on vivid (USERPTR-capable, so both of our I/O methods run on it):
    CPU idle, then subscribed by a process of its own, then (ours) by a nodelet in
    the camera's manager. impl: ours (a nodelet in a stock manager) | node (camera_node,
    a process of its own) | opencv_raw | sleep | roscpp (an empty stock manager) |
    roscpp_idle (ros::init and a NodeHandle, nothing else)."""
    diag.clear()
    name, dev, fmt, w, h, fps = VIVID
    procs = []
    if impl == "ours":
        procs.append(spawn([NODELET, "manager", "__name:=camera_manager"], log))
        time.sleep(1.0)
        procs.append(spawn([NODELET, "load", "servosila_engineer/Camera", "/camera_manager", "__name:=driver",
                            "__ns:=/" + name, "_device:=" + dev, "_pixel_format:=" + fmt, "_width:=%d" % w,
                            "_height:=%d" % h, "_fps:=%d" % fps, "_io_method:=" + io_method, "_buffers:=8"], log))
        wait_for(lambda: find_diag(name).get("state") == "idle", 120.0)
    elif impl == "node":
        procs.append(spawn([os.path.join(BIN, "camera_node"), "__name:=driver", "__ns:=/" + name, "_device:=" + dev,
                            "_pixel_format:=" + fmt, "_width:=%d" % w, "_height:=%d" % h, "_fps:=%d" % fps,
                            "_io_method:=" + io_method, "_buffers:=8"], log))
        wait_for(lambda: find_diag(name).get("state") == "idle", 120.0)
    elif impl == "opencv_raw":
        procs.append(spawn([os.path.join(BIN, "opencv_camera_baseline"), "__name:=driver", "__ns:=/" + name,
                            "_device:=" + dev, "_pixel_format:=" + fmt, "_width:=%d" % w, "_height:=%d" % h,
                            "_fps:=%d" % fps, "_convert_rgb:=false"], log))
        wait_for(lambda: "/%s/image_raw" % name in [t for t, _ in rospy.get_published_topics()], 120.0)
    elif impl == "sleep":
        procs.append(spawn(["sleep", "3600"], log))
    elif impl == "roscpp_idle":
        procs.append(spawn([os.path.join(BIN, "roscpp_idle")], log))
    else:  # roscpp: an empty nodelet manager, the floor of any roscpp process
        procs.append(spawn([NODELET, "manager", "__name:=camera_manager"], log))
    time.sleep(2.0)
    pid = procs[0].pid  # ours: the manager (the loader only waits)
    idle_detail = measure(pid, SECONDS)
    idle = idle_detail["cpu"]
    result = {"impl": impl, "io": io_method, "idle": idle, "idle_detail": idle_detail}
    if impl in ("ours", "node", "opencv_raw"):
        topic = "/%s/image_raw" % name
        subscribers = [("own process", ["standalone", "servosila_engineer/ImageStats"])]
        if impl == "ours":
            subscribers.append(("in the manager", ["load", "servosila_engineer/ImageStats", "/camera_manager"]))
        for where, how in subscribers:
            rospy.set_param("/bench_stats/topics", [topic])
            stats = spawn([NODELET] + how + ["__name:=bench_stats", "_test_pattern:=false", "_check_every:=0"], log)
            key = "bench_stats: " + topic
            wait_for(lambda: num(diag.get(key, {}), "frames") > 10, 120.0)
            time.sleep(2.0)
            a, da = dict(diag.get(key, {})), dict(find_diag(name))
            detail = measure(pid, SECONDS)
            busy = detail["cpu"]
            time.sleep(1.5)  # the reports that cover the window's end
            b, db = diag.get(key, {}), find_diag(name)
            frames = num(b, "frames") - num(a, "frames")
            span = num(b, "last stamp") - num(a, "last stamp")
            if impl in ("ours", "node"):
                copied = num(db, "bytes copied per frame")
                missing = num(db, "dropped frames") - num(da, "dropped frames")
                io = db.get("capture I/O", "?")
            else:
                try:
                    copied = float(rospy.get_param("/%s/driver/bytes_copied_per_frame" % name))
                except (KeyError, ValueError):
                    copied = float("nan")
                missing, io = float("nan"), "OpenCV (V4L2 backend, mmap)"
            result[where] = {"busy": busy, "rate": frames / span if span > 0 else 0.0,
                             "p50": num(b, "latency p50 (ms)"), "p99": num(b, "latency p99 (ms)"),
                             "copied": copied, "missing": missing, "frames": frames, "io": io, "detail": detail}
            stop([stats])
            time.sleep(1.0)
    stop(list(reversed(procs)))
    time.sleep(2.0)
    return result


# The four cameras on four vivid devices at the configured formats: the zoom camera on
# vivid's webcam input (which has 1280x720 at 50 fps), the Bayer cameras on its S-Video
# input, which scales to any size (744x480) and gives 29.97 fps with NTSC. If that input
# cannot be set up, the Bayer cameras run at the webcam input's nearest size, 640x480.
VIVID4 = [("front_zoom", "/dev/video4", "YUYV", 1280, 720, 50), ("stereo/left", "/dev/video6", "GRBG", 744, 480, 30),
          ("stereo/right", "/dev/video7", "GRBG", 744, 480, 30), ("rear", "/dev/video8", "GRBG", 744, 480, 30)]


def vivid4_cameras():
    ok = True
    for _, dev, fmt, _, _, _ in VIVID4:
        if fmt == "GRBG":
            r = subprocess.run(["v4l2-ctl", "-d", dev, "-i", "2", "-s", "ntsc"], stdout=subprocess.DEVNULL,
                               stderr=subprocess.STDOUT, check=False)
            ok = ok and r.returncode == 0
    if ok:
        return VIVID4
    print("bench: vivid's S-Video input could not be set: the Bayer cameras run at 640x480 (webcam input)", flush=True)
    for _, dev, fmt, _, _, _ in VIVID4:
        if fmt == "GRBG":
            subprocess.run(["v4l2-ctl", "-d", dev, "-i", "0"], stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT,
                           check=False)
    return [c if c[2] != "GRBG" else c[:3] + (640, 480, 30) for c in VIVID4]


def run_vivid4_case(io_method, cameras, log):
    """The four cameras in one manager with an in-process subscriber: the manager's CPU
    is the whole capture path (vivid draws its frames in kernel threads of its own)."""
    diag.clear()
    procs = [spawn([NODELET, "manager", "__name:=camera_manager"], log)]
    time.sleep(1.0)
    for name, dev, fmt, w, h, fps in cameras:
        procs.append(spawn([NODELET, "load", "servosila_engineer/Camera", "/camera_manager", "__name:=driver",
                            "__ns:=/" + name, "_device:=" + dev, "_pixel_format:=" + fmt, "_width:=%d" % w,
                            "_height:=%d" % h, "_fps:=%d" % fps, "_io_method:=" + io_method, "_buffers:=8"], log))
    wait_for(lambda: all(find_diag(c[0]).get("state") == "idle" for c in cameras), 180.0)
    time.sleep(2.0)
    pid = procs[0].pid
    idle_detail = measure(pid, SECONDS)
    idle = idle_detail["cpu"]
    topics = ["/%s/image_raw" % c[0] for c in cameras]
    rospy.set_param("/bench_stats/topics", topics)
    stats = spawn([NODELET, "load", "servosila_engineer/ImageStats", "/camera_manager", "__name:=bench_stats",
                   "_test_pattern:=false", "_check_every:=0"], log)
    wait_for(lambda: all(num(diag.get("bench_stats: " + t, {}), "frames") > 10 for t in topics), 180.0)
    time.sleep(2.0)
    before = dict((c[0], dict(find_diag(c[0]))) for c in cameras)
    sb = dict((t, dict(diag.get("bench_stats: " + t, {}))) for t in topics)
    detail = measure(pid, SECONDS)
    busy = detail["cpu"]
    time.sleep(1.5)
    rows = []
    for c, t in zip(cameras, topics):
        a, b = sb[t], diag.get("bench_stats: " + t, {})
        frames = num(b, "frames") - num(a, "frames")
        span = num(b, "last stamp") - num(a, "last stamp")
        d = find_diag(c[0])
        rows.append({"camera": c[0], "format": "%s %dx%d@%d" % c[2:], "rate": frames / span if span > 0 else 0.0,
                     "copied": num(d, "bytes copied per frame"), "io": d.get("capture I/O", "?"),
                     "missing": num(d, "dropped frames") - num(before[c[0]], "dropped frames"), "frames": frames,
                     "p50": num(b, "latency p50 (ms)"), "p99": num(b, "latency p99 (ms)")})
    stop([stats])
    stop(list(reversed(procs)))
    time.sleep(2.0)
    return {"io": io_method, "idle": idle, "busy": busy, "rows": rows, "idle_detail": idle_detail, "detail": detail}


def print_vivid4(results):
    print()
    print("Four cameras on vivid in one manager, subscriber in the manager:")
    print()
    print("| capture I/O | CPU idle | CPU subscribed | camera | format | bytes copied per frame | rate (fps) "
          "| latency p50 / p99 (ms) | frames missing |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in results:
        for i, x in enumerate(r["rows"]):
            head = "| %s | %.2f %% | %.1f %% " % (x["io"], r["idle"], r["busy"]) if i == 0 else "| | | "
            copied = "n/a" if x["copied"] != x["copied"] else "%d" % x["copied"]
            print(head + "| %s | %s | %s | %.1f | %.1f / %.1f | %s |" % (
                x["camera"], x["format"], copied, x["rate"], x["p50"], x["p99"], missing_of(x)))
    if len(results) == 2 and results[1]["busy"] > 0:
        print("ratio zero-copy / mmap + copy, four cameras, subscriber in the manager: CPU %.2f" % (
            results[0]["busy"] / results[1]["busy"]))


VIVID_NAMES = {("ours", "userptr"): "servosila_engineer, zero-copy (userptr)",
               ("ours", "mmap"): "servosila_engineer, mmap + copy (the fallback)",
               ("node", "userptr"): "servosila_engineer camera_node (a process of its own), zero-copy",
               ("opencv_raw", ""): "OpenCV baseline, raw", ("sleep", ""): "a sleeping process (sleep)",
               ("roscpp", ""): "an empty stock nodelet manager",
               ("roscpp_idle", ""): "a bare roscpp process (bench/roscpp_idle.cpp)"}


def print_where(vivid, vivid4):
    """Where each case's CPU goes: user against system time, our capture threads'
    share, and how often the process's threads wake."""
    print()
    print("Where the CPU goes (same windows as above; an in-manager subscriber's own work is in the manager's figure):")
    print()
    print("| driver | state | CPU | user | system | capture threads | wakeups/s (voluntary context switches) |")
    print("|---|---|---|---|---|---|---|")
    rows = []
    for r in vivid:
        name = VIVID_NAMES[(r["impl"], r["io"])]
        rows.append((name, "idle", r["idle_detail"]))
        for where in ("own process", "in the manager"):
            if where in r:
                rows.append((name, "subscriber " + where, r[where]["detail"]))
    for r in vivid4:
        name = "four vivid cameras in one manager, " + ("zero-copy" if r["io"] == "userptr" else "mmap + copy")
        rows.append((name, "idle", r["idle_detail"]))
        rows.append((name, "subscriber in the manager", r["detail"]))
    for name, state, d in rows:
        print("| %s | %s | %.2f %% | %.2f %% | %.2f %% | %.2f %% | %.1f |" % (
            name, state, d["cpu"], d["user"], d["system"], d["capture"], d["wakeups"]))


def print_vivid(results):
    names = VIVID_NAMES
    print()
    print("One camera, vivid YUYV 640x480@30 (the same kernel source for every driver), one run:")
    print()
    print("| driver | CPU idle | subscriber | CPU subscribed | bytes copied per frame | rate (fps) "
          "| latency p50 / p99 (ms) | frames missing |")
    print("|---|---|---|---|---|---|---|---|")
    for r in results:
        head = "| %s | %.2f %% " % (names[(r["impl"], r["io"])], r["idle"])
        rows = [(w, r[w]) for w in ("own process", "in the manager") if w in r]
        if not rows:
            print(head + "| - | - | - | - | - | - |")
        for i, (where, x) in enumerate(rows):
            miss = missing_of(x)
            copied = "n/a" if x["copied"] != x["copied"] else "%d" % x["copied"]
            print((head if i == 0 else "| | ") + "| %s | %.1f %% | %s | %.1f | %.1f / %.1f | %s |" % (
                where, x["busy"], copied, x["rate"], x["p50"], x["p99"], miss))
    by = dict(((r["impl"], r["io"]), r) for r in results)
    z, m = by.get(("ours", "userptr")), by.get(("ours", "mmap"))
    if z and m:
        for where in ("own process", "in the manager"):
            if where in z and where in m and m[where]["busy"] > 0:
                print("ratio zero-copy / mmap + copy, subscriber %s: CPU %.2f" % (
                    where, z[where]["busy"] / m[where]["busy"]))
    o = by.get(("opencv_raw", ""))
    if z and o and o.get("own process", {}).get("busy", 0) > 0:
        print("ratio zero-copy / OpenCV baseline, subscriber in its own process: CPU %.2f" % (
            z["own process"]["busy"] / o["own process"]["busy"]))


def run_vivid_all(log):
    """The vivid cases: one camera (every driver and floor), then four cameras."""
    vivid, vivid4 = [], []
    if not os.path.exists(VIVID[1]) or os.environ.get("SERVOSILA_BENCH_VIVID", "1") == "0":
        return vivid, vivid4
    for impl, io in (("ours", "userptr"), ("ours", "mmap"), ("node", "userptr"), ("opencv_raw", ""), ("sleep", ""),
                     ("roscpp_idle", ""), ("roscpp", "")):
        print("bench: vivid, %s %s ..." % (impl, io), flush=True)
        vivid.append(run_vivid_case(impl, io, log))
    # Four vivid devices instead of one (run_in_guest reloads its own for the tests).
    subprocess.run(["modprobe", "-r", "vivid"], check=False)
    r = subprocess.run(["modprobe", "vivid", "n_devs=4", "node_types=0x1,0x1,0x1,0x1", "vid_cap_nr=4,6,7,8"],
                       check=False)
    if r.returncode != 0:
        print("bench: cannot load four vivid devices: the four-camera zero-copy case is left out", flush=True)
        return vivid, vivid4
    time.sleep(1.0)
    cameras = vivid4_cameras()
    for io in ("userptr", "mmap"):
        print("bench: 4 vivid cameras, %s ..." % io, flush=True)
        vivid4.append(run_vivid4_case(io, cameras, log))
    return vivid, vivid4


def with_producers(cameras, log, cases):
    """Runs cases() while v4l2_test_producer feeds each camera's loopback device."""
    producers = [spawn([os.path.join(BIN, "v4l2_test_producer"), "--device", dev, "--format", fmt, "--width", str(w),
                        "--height", str(h), "--fps", str(fps)], log) for _, dev, fmt, w, h, fps in cameras]
    time.sleep(2.0)
    try:
        return cases()
    finally:
        stop(producers)
        time.sleep(2.0)


def run_loopback_all(log):
    """v4l2loopback: one camera in a format both drivers take (OpenCV's V4L2 backend did
    not open GRBG), then the four cameras at their configured formats."""
    if os.environ.get("SERVOSILA_BENCH_LOOPBACK", "1") == "0":
        return []
    one = [("front_zoom", "/dev/video0", "YUYV", 640, 480, 30)]

    def single():
        out = []
        for impl in ("ours", "opencv_raw", "opencv_bgr"):
            print("bench: 1 camera, %s ..." % impl, flush=True)
            out.append(run_case("1 camera, YUYV 640x480@30", impl, one, log))
        return out

    def four():
        print("bench: 4 cameras, ours ...", flush=True)
        out = [run_case("4 cameras, configured", "ours", CAMERAS, log, in_manager=True)]
        print("bench: 4 cameras, opencv_bgr ...", flush=True)
        out.append(run_case("4 cameras, configured", "opencv_bgr", CAMERAS, log))
        return out

    return with_producers(one, log, single) + with_producers(CAMERAS, log, four)


LOOPBACK_NAMES = {"ours": "servosila_engineer", "opencv_raw": "OpenCV baseline, raw",
                  "opencv_bgr": "OpenCV baseline, bgr8"}


def print_loopback(results):
    names = LOOPBACK_NAMES
    print()
    print("v4l2loopback (no USERPTR: our driver copies once), fed by v4l2_test_producer:")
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
            miss = missing_of(x)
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


def main():
    rospy.init_node("camera_bench", anonymous=True, disable_signals=True)
    rospy.Subscriber("/diagnostics", DiagnosticArray, on_diag)
    log = open(os.path.join(os.environ.get("SERVOSILA_GUEST_OUT", "/tmp"), "camera_bench.log"), "w")
    vivid, vivid4 = run_vivid_all(log)
    results = run_loopback_all(log)
    # The raw figures first, so that a report that cannot be printed loses nothing.
    with open(os.path.join(os.environ.get("SERVOSILA_GUEST_OUT", "/tmp"), "camera_bench.json"), "w") as f:
        json.dump({"vivid": vivid, "vivid4": vivid4, "loopback": results}, f, indent=1)
    if vivid:
        print_vivid(vivid)
    if vivid4:
        print_vivid4(vivid4)
    if vivid or vivid4:
        print_where(vivid, vivid4)
    if results:
        print_loopback(results)
    print("CPU: %% of one core (user + system) of the driver's processes over %.0f s windows." % SECONDS)
    print("latency: header stamp to receipt by a subscriber process; ours stamps at capture,")
    print("the baseline at publish, so its figure leaves out the time a frame waits in it.")

if __name__ == "__main__":
    sys.exit(main())
