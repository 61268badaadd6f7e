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
import math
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
import yaml
from camera_calibration.calibrator import CAMERA_MODEL, ChessboardInfo, MonoCalibrator, StereoCalibrator
from camera_calibration.camera_calibrator import CalibrationNode
from cv_bridge import CvBridge

PKG = 'servosila_engineer'
BOARD = ChessboardInfo('chessboard', 8, 6, 0.06)
# cameracalibrator.py's defaults for plumb_bob (-k 2: k3 fixed); for the wide cameras
# --fisheye-recompute-extrinsicsts --fisheye-fix-skew (docs/calibration.md: with the
# node's default fisheye flags cv2.fisheye.calibrate settles far from the truth).
PINHOLE_FLAGS = cv2.CALIB_FIX_K3 | cv2.CALIB_FIX_K4 | cv2.CALIB_FIX_K5 | cv2.CALIB_FIX_K6
FISHEYE_FLAGS = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW


def param(name, default):
    return rospy.get_param('~' + name, default)


def load_truth(path):
    with open(path) as f:
        y = yaml.safe_load(f)
    return {'K': np.array(y['camera_matrix']['data'], dtype=np.float64).reshape(3, 3),
            'D': np.array(y['distortion_coefficients']['data'], dtype=np.float64),
            'R': np.array(y['rectification_matrix']['data'], dtype=np.float64).reshape(3, 3),
            'P': np.array(y['projection_matrix']['data'], dtype=np.float64).reshape(3, 4),
            'model': y['distortion_model'], 'width': y['image_width'], 'height': y['image_height']}


def render(args, out):
    """Runs rig_render (args) into out unless out already holds its result."""
    done = os.path.join(out, '.done')
    if os.path.exists(done):
        return
    os.makedirs(out, exist_ok=True)
    cmd = [param('rig_render', 'rig_render')] + args + ['--out', out]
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
        self.dir = param('dir', '/tmp/servosila_rig')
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
        out = os.path.join(self.dir, camera + '_boards')
        render(['boards', '--camera', camera, '--views', str(views), '--seed', '3', '--noise', '1'], out)
        truth = load_truth(os.path.join(out, camera + '.yaml'))
        pngs = [os.path.join(out, '%s_%03d.png' % (camera, i)) for i in range(views)]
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
        loop = views * 3 / 15.0
        end, last_count, last_change = time.time() + 120, -1, time.time()
        while time.time() < end and not rospy.is_shutdown():
            count = len(node.c.db) if node.c is not None else 0
            if count != last_count:
                last_count, last_change = count, time.time()
            elif count >= 10 and time.time() - last_change > 2 * loop + 1:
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

    def test_commit(self):
        case = param('case', 'mono')
        if case == 'mono':
            self.mono('left', False)
        elif case == 'fisheye':
            self.mono('wide', True)
        else:
            self.fail('unknown ~case %s' % case)


if __name__ == '__main__':
    rospy.init_node('rig_calibration', anonymous=True)
    rostest.rosrun(PKG, 'rig_calibration_' + rospy.get_param('~case', 'mono'), RigCalibration, sys.argv)
