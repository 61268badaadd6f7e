#!/usr/bin/python3
"""The rendered rig through the camera drivers (rig_calibration.test, issue 21).

rig_render draws checkerboard views and the textured room through cameras whose model
is known exactly; the project's camera drivers replay them as their cameras give them
(Bayer GRBG, 744x480). One case per run (--case):

  mono, fisheye: camera_calibration's own CalibrationNode (what cameracalibrator.py
    runs, without its window), service check on, fed by the driver's image_mono, then
    its do_upload (the Commit button) to the driver's set_camera_info. Checked: the
    commit succeeds; the camera publishes the new calibration on its next frame; it is
    saved to ~camera_info_url; fx, fy, cx, cy within 1 % of the truth.
  stereo: camera_calibration's StereoCalibrator on the pair's board views, committed
    to both drivers as do_upload does; then the room, replayed by the pair, through
    launch/stereo.launch: the depth of the table top and of the box faces at 1 m and
    2 m against the renderer's depth, and the cloud's coverage of the textured pixels.

Figures are printed (they reach the test log) and written to --json.
"""

import json
import os
import subprocess
import sys
import threading
import time
import unittest

import cv2
import numpy as np
import rospy
import rostest
import sensor_msgs.msg
from camera_calibration.calibrator import CAMERA_MODEL, ChessboardInfo, MonoCalibrator, StereoCalibrator
from camera_calibration.camera_calibrator import CalibrationNode

PKG = 'servosila_engineer'
BOARD = ChessboardInfo('chessboard', 8, 6, 0.06)
# cameracalibrator.py's defaults for plumb_bob (-k 2: k3 fixed); for the wide cameras
# --fisheye-recompute-extrinsicsts --fisheye-fix-skew (docs/calibration.md: with the
# node's default fisheye flags cv2.fisheye.calibrate settles far from the truth).
PINHOLE_FLAGS = cv2.CALIB_FIX_K3 | cv2.CALIB_FIX_K4 | cv2.CALIB_FIX_K5 | cv2.CALIB_FIX_K6
FISHEYE_FLAGS = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW


def BOARD_ARGS(camera, views):
    return ['boards', '--camera', camera, '--views', str(views), '--seed', '1' if camera == 'stereo' else '3',
            '--noise', '1']


ROOM_ARGS = ['room', '--seed', '1', '--noise', '1']


def prepare(directory, exe, views=20):
    """Renders every set and writes the raw files the cameras take (for the V4L2 test
    machine: its producers need them before they start, and rendering there is slow)."""
    import shutil
    shutil.rmtree(os.path.join(directory, 'camera_info'), ignore_errors=True)  # each run starts uncalibrated
    for camera, raw in (('left', 'mono.raw'), ('wide', 'wide.raw')):
        out = os.path.join(directory, camera + '_boards')
        render(BOARD_ARGS(camera, views), out, exe)
        write_replay([os.path.join(out, '%s_%03d.png' % (camera, i)) for i in range(views)],
                     os.path.join(directory, raw), 3)
    render(BOARD_ARGS('stereo', views), os.path.join(directory, 'stereo_boards'), exe)
    room = os.path.join(directory, 'room')
    render(ROOM_ARGS, room, exe)
    for side in ('left', 'right'):
        write_replay([os.path.join(room, side + '.png')], os.path.join(directory, 'room_%s.raw' % side), 2)


def param(name, default):
    return rospy.get_param('~' + name, default)


sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'calibration'))
from calibrate_rendered import load_images, load_yaml_info as load_truth  # noqa: E402 (shared with the headless check)


def render(args, out, exe=None):
    """Runs rig_render (args) into out unless out already holds its result."""
    done = os.path.join(out, '.done')
    if os.path.exists(done):
        return
    os.makedirs(out, exist_ok=True)
    cmd = [exe or param('rig_render', 'rig_render')] + args + ['--out', out]
    print('$ ' + ' '.join(cmd), flush=True)
    subprocess.check_call(cmd)
    open(done, 'w').close()


def write_replay(pngs, path, repeat):
    """The Bayer PNGs as a raw replay file (each frame `repeat` times), through a rename."""
    tmp = path + '.part'
    with open(tmp, 'wb') as f:
        for p in pngs:
            raw = cv2.imread(p, cv2.IMREAD_UNCHANGED)
            if raw is None or raw.ndim != 2:
                raise RuntimeError('%s: not an 8-bit Bayer image' % p)
            for _ in range(repeat):
                f.write(raw.tobytes())
    os.rename(tmp, path)


class InfoWatch:
    """The camera_info messages of one camera, as they arrive."""

    def __init__(self, topic):
        self.lock = threading.Lock()
        self.infos = []
        self.sub = rospy.Subscriber(topic, sensor_msgs.msg.CameraInfo, self.on_info, queue_size=10)

    def on_info(self, m):
        with self.lock:
            self.infos.append(m)

    def after(self, stamp, timeout=20.0):
        end = time.time() + timeout
        while time.time() < end and not rospy.is_shutdown():
            with self.lock:
                for m in self.infos:
                    if m.header.stamp > stamp:
                        return m
            time.sleep(0.05)
        return None


def relative_errors(K, truth_K):
    names = [('fx', 0, 0), ('fy', 1, 1), ('cx', 0, 2), ('cy', 1, 2)]
    return {n: abs(K[i][j] - truth_K[i][j]) / truth_K[i][j] for n, i, j in names}


class RigCalibration(unittest.TestCase):
    def setUp(self):
        self.dir = param('dir', '/tmp/servosila_rig')  # written: calibrations, replay files, figures
        self.frames = param('frames', self.dir)  # the rendered views (read-only in the V4L2 machine)
        self.v4l2 = param('v4l2', False)  # the cameras capture v4l2loopback devices: no replay files
        self.figures = {}

    def tearDown(self):
        path = param('json', '')
        if path:
            old = {}
            if os.path.exists(path):
                with open(path) as f:
                    old = json.load(f)
            old.update(self.figures)
            with open(path, 'w') as f:
                json.dump(old, f, indent=1)

    def mono(self, camera, fisheye):
        """rig_render's `camera` views, replayed by the driver at ~camera_ns."""
        ns = param('camera_ns', '/mono_rig')
        views = param('views', 20)
        out = os.path.join(self.frames, camera + '_boards')
        render(BOARD_ARGS(camera, views), out)
        truth = load_truth(os.path.join(out, camera + '.yaml'))
        pngs = [os.path.join(out, '%s_%03d.png' % (camera, i)) for i in range(views)]
        if not self.v4l2:
            write_replay(pngs, param('replay_file', ''), 3)
        watch = InfoWatch(ns + '/camera_info')

        class Node(CalibrationNode):
            def handle_monocular(node, msg):
                if node.c is None:
                    node.c = MonoCalibrator(node._boards, node._calib_flags, node._fisheye_calib_flags,
                                            node._pattern, name=camera, checkerboard_flags=cv2.CALIB_CB_FAST_CHECK)
                    if fisheye:
                        node.c.set_cammodel(CAMERA_MODEL.FISHEYE)  # the window's CAMERA MODEL button
                CalibrationNode.handle_monocular(node, msg)

        # service_check: as cameracalibrator.py without --no-service-check, it waits for
        # <camera>/set_camera_info (and quits if it is missing).
        node = Node([BOARD], service_check=True, flags=PINHOLE_FLAGS, fisheye_flags=FISHEYE_FLAGS, camera_name=camera,
                    queue_size=1)
        # Until the replay has gone round twice with no new sample (the calibrator
        # takes a view only if it adds to the ones it has), or 120 s.
        loop = views * 3 / 30.0  # s: each view 3 frames at 30 fps
        end, last_count, last_change = time.time() + 120, -1, time.time()
        while time.time() < end and not rospy.is_shutdown():
            count = len(node.c.db) if node.c is not None else 0
            if count != last_count:
                last_count, last_change = count, time.time()
            elif count >= 10 and time.time() - last_change > 3 * loop + 2:
                break
            time.sleep(0.2)
        self.assertIsNotNone(node.c, 'no image from %s/image_mono' % ns)
        samples = len(node.c.db)
        print('%s: %d samples of %d views' % (camera, samples, views), flush=True)
        self.assertGreaterEqual(samples, 10, 'the calibrator took only %d samples' % samples)
        node.c.do_calibration()
        self.assertTrue(node.do_upload(), 'Commit (set_camera_info on %s) failed' % ns)
        committed = rospy.Time.now()
        info = watch.after(committed)
        self.assertIsNotNone(info, 'no camera_info from %s after the commit' % ns)
        self.assertEqual(info.distortion_model, 'equidistant' if fisheye else 'plumb_bob')
        K = np.array(info.K).reshape(3, 3)
        errors = relative_errors(K, truth['K'])
        print('%s published: fx %.3f fy %.3f cx %.3f cy %.3f (truth %.3f %.3f %.3f %.3f); errors %s' %
              (camera, K[0][0], K[1][1], K[0][2], K[1][2], truth['K'][0][0], truth['K'][1][1], truth['K'][0][2],
               truth['K'][1][2], ', '.join('%s %.3f %%' % (n, 100 * e) for n, e in errors.items())), flush=True)
        self.figures[camera] = {'samples': samples, 'K': list(info.K), 'D': list(info.D),
                                'errors_percent': {n: 100 * e for n, e in errors.items()}}
        for n, e in errors.items():
            self.assertLess(e, 0.01, '%s %.3f %% off the truth' % (n, 100 * e))
        saved = load_truth(param('calibration_file', ''))
        self.assertEqual(list(saved['K'].ravel()), list(info.K), 'the saved file is not what is published')
        self.assertEqual(list(saved['D']), list(info.D))
        return info

    def stereo_commit(self, boards, views):
        """StereoCalibrator on the pair's board views, committed as the Commit button does."""
        left, right = load_images(boards, 'left', views), load_images(boards, 'right', views)
        node = CalibrationNode([BOARD], service_check=True, flags=PINHOLE_FLAGS, fisheye_flags=FISHEYE_FLAGS,
                               camera_name='stereo', queue_size=1)
        node.c = StereoCalibrator([BOARD], PINHOLE_FLAGS, FISHEYE_FLAGS, name='stereo',
                                  checkerboard_flags=cv2.CALIB_CB_FAST_CHECK)
        node.c.cal(left, right)
        epipolar = [e for e in (node.c.epipolar_error_from_images(l, r) for l, r in zip(left, right)) if e is not None]
        rms = float(np.sqrt(np.mean(np.square(epipolar))))
        print('stereo: epipolar error RMS %.4f px over %d pairs (worst %.4f px), baseline %.5f m' %
              (rms, len(epipolar), max(epipolar), float(np.linalg.norm(node.c.T))), flush=True)
        self.figures['stereo_calibration'] = {'epipolar_rms_px': rms, 'epipolar_max_px': max(epipolar),
                                              'pairs': len(epipolar), 'baseline_m': float(np.linalg.norm(node.c.T))}
        self.assertLess(rms, 0.25)
        watches = {s: InfoWatch('/stereo/%s/camera_info' % s) for s in ('left', 'right')}
        self.assertTrue(node.do_upload(), 'Commit (set_camera_info on /stereo/left and /stereo/right) failed')
        committed, published = rospy.Time.now(), {}
        for side, want in zip(('left', 'right'), node.c.as_message()):
            info = watches[side].after(committed)
            self.assertIsNotNone(info, 'no camera_info from /stereo/%s after the commit' % side)
            self.assertEqual(list(want.K), list(info.K))
            self.assertEqual(list(want.P), list(info.P))
            published[side] = info
        return committed, published

    def test_commit(self):
        case = param('case', 'mono')
        if case == 'mono':
            self.mono('left', False)
        elif case == 'fisheye':
            self.mono('wide', True)
        elif case == 'stereo':
            self.stereo()
        else:
            self.fail('unknown ~case %s' % case)

    def stereo(self):
        views = param('views', 20)
        room = os.path.join(self.frames, 'room')
        render(ROOM_ARGS, room)
        for side in ('left', 'right'):  # the pair replays the room from now on
            if not self.v4l2:
                write_replay([os.path.join(room, side + '.png')], os.path.join(self.dir, 'room_%s.raw' % side), 2)
        boards = os.path.join(self.frames, 'stereo_boards')
        render(BOARD_ARGS('stereo', views), boards)
        committed, infos = self.stereo_commit(boards, views)
        cloud, disparity = self.cloud_after(committed)
        self.depth_checks(room, infos['left'], cloud, disparity)

    def cloud_after(self, stamp):
        """The first /stereo/points2 (and its disparity) of frames captured after stamp."""
        got, lock = {}, threading.Lock()

        def keep(kind):
            def cb(m):
                with lock:
                    if m.header.stamp > stamp:
                        got.setdefault(kind, {})[m.header.stamp.to_nsec()] = m
            return cb
        from stereo_msgs.msg import DisparityImage
        from diagnostic_msgs.msg import DiagnosticArray
        diags = {}

        def keep_diag(m):
            with lock:
                for st in m.status:
                    if 'stereo' in st.name or 'driver: capture' in st.name:
                        diags[st.name] = '%s (%s)' % (st.message, ', '.join('%s %s' % (kv.key, kv.value)
                                                                           for kv in st.values))
        subs = [rospy.Subscriber('/diagnostics', DiagnosticArray, keep_diag, queue_size=20),rospy.Subscriber('/stereo/points2', sensor_msgs.msg.PointCloud2, keep('cloud'), queue_size=2),
                rospy.Subscriber('/stereo/disparity', DisparityImage, keep('disparity'), queue_size=2)]
        end = time.time() + param('cloud_timeout', 60.0)
        while time.time() < end and not rospy.is_shutdown():
            with lock:
                both = set(got.get('cloud', {})) & set(got.get('disparity', {}))
                if both:
                    t = min(both)
                    for s in subs:
                        s.unregister()
                    return got['cloud'][t], got['disparity'][t]
            time.sleep(0.05)
        with lock:
            said = '\n'.join('  %s: %s' % kv for kv in sorted(diags.items()))
        self.fail('no /stereo/points2 with its disparity within %.0f s of the commit; diagnostics:\n%s' %
                  (param('cloud_timeout', 60.0), said))

    def depth_checks(self, room, left_info, cloud, disparity):
        """The cloud against the renderer's depth: per region and its coverage."""
        with open(os.path.join(room, 'room.json')) as f:
            truth = json.load(f)
        tl, tr = load_truth(os.path.join(room, 'left.yaml')), load_truth(os.path.join(room, 'right.yaml'))
        depth_l = np.load(os.path.join(room, 'left_depth.npy'))
        depth_r = np.load(os.path.join(room, 'right_depth.npy'))
        h, w = cloud.height, cloud.width
        self.assertEqual((h, w), (480, 744), 'the cloud is not organised like the image')
        self.assertEqual(cloud.header.frame_id, 'stereo_left_optical_frame')
        off = {f.name: f.offset for f in cloud.fields}
        raw = np.frombuffer(cloud.data, dtype=np.uint8).reshape(h, w, cloud.point_step)
        xyz = np.stack([raw[:, :, off[c]:off[c] + 4].copy().view(np.float32)[:, :, 0] for c in 'xyz'], -1)
        # The rectified pixel's ray in the left camera's frame (p_rect = R p_camera), then
        # where the renderer's depth says it ends.
        R = np.array(left_info.R).reshape(3, 3)
        P = np.array(left_info.P).reshape(3, 4)
        u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
        rays = np.stack([(u - P[0, 2]) / P[0, 0], (v - P[1, 2]) / P[1, 1], np.ones_like(u)], -1) @ R  # R^T each
        pix, _ = cv2.projectPoints(rays.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), tl['K'], tl['D'])
        pix = np.rint(pix.reshape(h, w, 2)).astype(int)
        inside = (pix[..., 0] >= 1) & (pix[..., 0] < w - 1) & (pix[..., 1] >= 1) & (pix[..., 1] < h - 1)
        px, py = np.clip(pix[..., 0], 1, w - 2), np.clip(pix[..., 1], 1, h - 2)
        z_true = depth_l[py, px]
        # Away from depth edges: the 3x3 neighbourhood within 1 % (a pixel there has one truth).
        nb = np.stack([depth_l[py + dy, px + dx] for dy in (-1, 0, 1) for dx in (-1, 0, 1)], -1)
        smooth = inside & (z_true > 0) & (np.abs(nb - z_true[..., None]).max(-1) < 0.01 * z_true)
        X = rays * (z_true / rays[..., 2])[..., None]  # the truth point (left camera frame)
        # Seen by the right camera too (not outside its image, not hidden there).
        rl = truth['right_to_left']
        Rrl, _ = cv2.Rodrigues(np.array(rl['rvec']))
        Xr = (X - np.array(rl['t'])) @ Rrl  # R_rl^T (X - t)
        rpix, _ = cv2.projectPoints(Xr.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), tr['K'], tr['D'])
        rpix = np.rint(rpix.reshape(h, w, 2)).astype(int)
        rin = (rpix[..., 0] >= 0) & (rpix[..., 0] < w) & (rpix[..., 1] >= 0) & (rpix[..., 1] < h) & (Xr[..., 2] > 0)
        zr = depth_r[np.clip(rpix[..., 1], 0, h - 1), np.clip(rpix[..., 0], 0, w - 1)]
        seen = rin & (np.abs(zr - Xr[..., 2]) < 0.01 * Xr[..., 2])
        vw = disparity.valid_window
        window = np.zeros((h, w), bool)
        window[vw.y_offset:vw.y_offset + vw.height, vw.x_offset:vw.x_offset + vw.width] = True
        est = xyz @ R  # the cloud in the left camera's frame: R^T p_rect
        finite = np.isfinite(est).all(-1)
        rel = np.where(finite, np.abs(est[..., 2] - X[..., 2]) / np.maximum(X[..., 2], 1e-9), np.inf)
        measured = smooth & seen & window
        covered = measured & (rel < 0.05)
        coverage = covered.sum() / max(measured.sum(), 1)
        print('stereo: valid window x %d..%d; %d textured pixels seen by both cameras; %.2f %% have a point within 5 %%'
              % (vw.x_offset, vw.x_offset + vw.width, measured.sum(), 100 * coverage), flush=True)
        near, far = truth['near_face_xy'], truth['far_face_xy']
        tx = truth['table_top_xz']
        regions = {
            'box face at 1 m': (np.abs(X[..., 2] - truth['near_face_z']) < 0.002) & (X[..., 0] > near[0] + 0.01) &
            (X[..., 0] < near[1] - 0.01) & (X[..., 1] > near[2] + 0.01) & (X[..., 1] < near[3] - 0.01), 
            'box face at 2 m': (np.abs(X[..., 2] - truth['far_face_z']) < 0.004) & (X[..., 0] > far[0] + 0.01) &
            (X[..., 0] < far[1] - 0.01) & (X[..., 1] > far[2] + 0.01) & (X[..., 1] < far[3] - 0.01),
            'table top': (np.abs(X[..., 1] - truth['table_top_y']) < 0.002) & (X[..., 0] > tx[0] + 0.02) &
            (X[..., 0] < tx[1] - 0.02) & (X[..., 2] > tx[2] + 0.02) & (X[..., 2] < tx[3] - 0.02)}
        limits = {'box face at 1 m': 0.01, 'box face at 2 m': 0.02, 'table top': 0.02}
        self.figures['stereo_depth'] = {'coverage': float(coverage), 'textured_pixels_seen': int(measured.sum()),
                                        'valid_window': [vw.x_offset, vw.y_offset, vw.width, vw.height]}
        for name, mask in regions.items():
            m = mask & measured
            vals = rel[m & finite]
            z_est = np.median(est[..., 2][m & finite]) if vals.size else float('nan')
            z_truth = np.median(X[..., 2][m]) if m.any() else float('nan')
            med = abs(z_est - z_truth) / z_truth if vals.size else float('inf')
            p90 = float(np.percentile(vals, 90)) if vals.size else float('inf')
            print('stereo: %s: %d pixels, %d with a point; median depth %.4f m, truth %.4f m (%.3f %%); '
                  'per-pixel error median %.3f %%, 90th percentile %.3f %%' %
                  (name, m.sum(), vals.size, z_est, z_truth, 100 * med, 100 * float(np.median(vals)) if vals.size else
                   float('inf'), 100 * p90), flush=True)
            self.figures['stereo_depth'][name] = {'pixels': int(m.sum()), 'points': int(vals.size),
                                                  'median_depth_m': float(z_est), 'truth_m': float(z_truth),
                                                  'error_percent': 100 * float(med), 'p90_percent': 100 * p90}
            self.assertGreater(m.sum(), 200, '%s: too few pixels to judge' % name)
            self.assertLess(med, limits[name], '%s: depth %.4f m against %.4f m' % (name, z_est, z_truth))
        self.assertGreaterEqual(coverage, 0.9, 'the cloud covers %.1f %% of the textured pixels' % (100 * coverage))


if __name__ == '__main__':
    if len(sys.argv) == 4 and sys.argv[1] == '--prepare':  # rig_calibration.py --prepare DIR RIG_RENDER
        prepare(sys.argv[2], sys.argv[3])
        sys.exit(0)
    rospy.init_node('rig_calibration', anonymous=True)
    rostest.rosrun(PKG, rospy.get_param('~name', 'rig_calibration') + '_' + rospy.get_param('~case', 'mono'),
                   RigCalibration, sys.argv)
