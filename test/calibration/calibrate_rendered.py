#!/usr/bin/python3
"""Headless calibration check on the rendered rig (issue 21).

rig_render draws checkerboard views through cameras whose model is known exactly (the
lab's stereo pair, plumb_bob; a wide-angle equidistant camera); camera_calibration's own
calibrator classes (MonoCalibrator, StereoCalibrator: the code cameracalibrator.py runs,
here without a ROS node or GUI, fed with the Bayer images demosaiced as image_proc does)
calibrate them, and the result is checked against the truth:

  - intrinsics fx, fy, cx, cy within 1 % of the truth;
  - reprojection RMS below 0.3 px (solvePnP with the calibrated model, per view, against
    the calibrator's corners);
  - stereo: epipolar error below 0.25 px (the calibrator's epipolar_error, on its
    rectified corners), baseline within 1 %;
  - straightness after rectification with the calibrated model: lines fitted to the
    rectified corner rows and columns, and to the room's long straight edges (their true
    images, rectified with the calibrated model), max residual below 0.5 px.

Every figure is printed and written to a JSON file (--json); --xml FILE writes a JUnit
report (one case per check). Exits non-zero, naming the failed checks, on any failure.
Run with /usr/bin/python3 (Debian's python3-camera-calibration, python3-opencv).
"""

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET

import cv2
import numpy as np
from camera_calibration.calibrator import (CAMERA_MODEL, ChessboardInfo, MonoCalibrator, StereoCalibrator)

HERE = os.path.dirname(os.path.abspath(__file__))
# The calibrator node's defaults for plumb_bob: 2 radial coefficients (k3 = 0, fixed), the
# fast check on. For equidistant, the node's --fisheye-recompute-extrinsicsts and
# --fisheye-fix-skew: with its default fisheye flags (0) cv2.fisheye.calibrate settles far
# from the truth on these exact views (fx about 280 for 380; the figure is printed and
# kept as mono_fisheye.default_flags), so the wide cameras must be calibrated with those two.
PINHOLE_FLAGS = cv2.CALIB_FIX_K3 | cv2.CALIB_FIX_K4 | cv2.CALIB_FIX_K5 | cv2.CALIB_FIX_K6
FISHEYE_FLAGS = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
CB_FLAGS = cv2.CALIB_CB_FAST_CHECK

LIMITS = {'intrinsics_rel': 0.01, 'rms_px': 0.3, 'epipolar_px': 0.25, 'straightness_px': 0.5, 'baseline_rel': 0.01}


class Checks:
    """Named pass/fail checks with their figures, for the summary, the JSON and JUnit."""

    def __init__(self):
        self.cases = []  # (name, ok, message, seconds)

    def check(self, name, ok, message, seconds=0.0):
        self.cases.append((name, bool(ok), message, seconds))
        print('  %-4s %-44s %s' % ('ok' if ok else 'FAIL', name, message))

    def failed(self):
        return [c for c in self.cases if not c[1]]

    def write_xml(self, path, total_seconds):
        suite = ET.Element('testsuite', name='calibrate_rendered', tests=str(len(self.cases)),
                           failures=str(len(self.failed())), errors='0', time='%.3f' % total_seconds)
        for name, ok, message, seconds in self.cases:
            case = ET.SubElement(suite, 'testcase', classname='calibrate_rendered', name=name,
                                 time='%.3f' % seconds)
            if not ok:
                ET.SubElement(case, 'failure', message=message).text = message
        suites = ET.Element('testsuites', tests=str(len(self.cases)), failures=str(len(self.failed())))
        suites.append(suite)
        ET.ElementTree(suites).write(path, encoding='utf-8', xml_declaration=True)


def find_rig_render(given):
    if given:
        return given
    candidates = [os.environ.get('RIG_RENDER', ''),
                  os.path.join(HERE, '..', '..', '.ws', 'devel', 'lib', 'servosila_engineer', 'rig_render'),
                  shutil.which('rig_render') or '']
    for c in candidates:
        if c and os.access(c, os.X_OK):
            return os.path.abspath(c)
    sys.exit('calibrate_rendered: rig_render not found (build it, or pass --rig-render PATH or set RIG_RENDER)')


def render(rig_render, camera, out, views, seed, noise, extra=()):
    """Starts rig_render for one set of views; returns the process."""
    cmd = [rig_render, 'boards', '--camera', camera, '--views', str(views), '--seed', str(seed), '--noise',
           str(noise), '--out', out] + list(extra)
    print('$ ' + ' '.join(cmd), flush=True)
    return subprocess.Popen(cmd)


def load_yaml_info(path):
    """The camera_info YAML rig_render writes (camera_calibration_parsers' format)."""
    import yaml
    with open(path) as f:
        y = yaml.safe_load(f)
    return {'K': np.array(y['camera_matrix']['data'], dtype=np.float64).reshape(3, 3),
            'D': np.array(y['distortion_coefficients']['data'], dtype=np.float64),
            'R': np.array(y['rectification_matrix']['data'], dtype=np.float64).reshape(3, 3),
            'P': np.array(y['projection_matrix']['data'], dtype=np.float64).reshape(3, 4),
            'model': y['distortion_model']}


def load_images(directory, camera, n):
    """The Bayer GRBG views, demosaiced to BGR as image_proc does (OpenCV's BayerGB)."""
    images = []
    for i in range(n):
        raw = cv2.imread(os.path.join(directory, '%s_%03d.png' % (camera, i)), cv2.IMREAD_UNCHANGED)
        if raw is None:
            sys.exit('calibrate_rendered: cannot read view %d of %s in %s' % (i, camera, directory))
        images.append(cv2.cvtColor(raw, cv2.COLOR_BayerGB2BGR))
    return images


def intrinsics_checks(checks, label, K, truth_K):
    figures = {}
    for name, (r, c) in (('fx', (0, 0)), ('fy', (1, 1)), ('cx', (0, 2)), ('cy', (1, 2))):
        got, want = float(K[r, c]), float(truth_K[r, c])
        rel = abs(got - want) / want
        figures[name] = {'calibrated': got, 'truth': want, 'rel_error': rel}
        checks.check('%s_%s_within_1pct' % (label, name), rel < LIMITS['intrinsics_rel'],
                     '%s %.3f, truth %.3f (%.3f %%)' % (name, got, want, 100 * rel))
    return figures


def reprojection_rms(calibrator, corners_list, fisheye):
    """RMS (px) of the calibrated model's reprojection: each view's pose by solvePnP."""
    K, D = calibrator.intrinsics, calibrator.distortion
    errors = []
    for corners, board in corners_list:
        obj = calibrator.mk_object_points([board], True)[0].reshape(-1, 3).astype(np.float64)
        img = corners.reshape(-1, 2).astype(np.float64)
        if fisheye:
            # solvePnP on the fisheye-undistorted corners (normalized), then project.
            und = cv2.fisheye.undistortPoints(img.reshape(-1, 1, 2), K, D).reshape(-1, 2)
            ok, rvec, tvec = cv2.solvePnP(obj, und, np.eye(3), None)
            proj, _ = cv2.fisheye.projectPoints(obj.reshape(-1, 1, 3), rvec, tvec, K, D)
        else:
            ok, rvec, tvec = cv2.solvePnP(obj, img, K, D)
            proj, _ = cv2.projectPoints(obj, rvec, tvec, K, D)
        if not ok:
            continue
        errors.append(np.sum((proj.reshape(-1, 2) - img) ** 2, axis=1))
    e = np.concatenate(errors)
    return float(np.sqrt(e.mean())), float(np.sqrt(e.max()))


def truth_error(corners_list, views, camera):
    """RMS and max (px) of the calibrator's corners against the true projections."""
    errors = []
    for (corners, _), view in zip(corners_list, views):
        found = corners.reshape(-1, 2)
        truth = np.array(view[camera]['corners'])
        a = np.linalg.norm(found - truth, axis=1)
        b = np.linalg.norm(found[::-1] - truth, axis=1)
        errors.append(a if a.mean() < b.mean() else b)
    e = np.concatenate(errors)
    return float(np.sqrt((e ** 2).mean())), float(e.max())


def line_residual_max(points):
    """Max distance (px) of points from their total-least-squares line."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    c = p - p.mean(axis=0)
    _, _, vt = np.linalg.svd(c, full_matrices=False)
    return float(np.max(np.abs(c @ vt[1])))


def board_straightness(rectified_list, board):
    """Max line residual (px) over every row and column of every view's rectified corners."""
    worst = 0.0
    for pts in rectified_list:
        grid = pts.reshape(board.n_rows, board.n_cols, 2)
        for r in range(board.n_rows):
            worst = max(worst, line_residual_max(grid[r]))
        for c in range(board.n_cols):
            worst = max(worst, line_residual_max(grid[:, c]))
    return worst


def model_agreement(cal, truth, fisheye, step=8):
    """Max and RMS (px) over the image of the calibrated model against the true one: each
    pixel's true ray, projected by the calibrated model."""
    w, h = cal.size
    u, v = np.meshgrid(np.arange(4, w - 4, step, dtype=np.float64), np.arange(4, h - 4, step, dtype=np.float64))
    px = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    zero = np.zeros(3)
    if fisheye:
        n = cv2.fisheye.undistortPoints(px, truth['K'], truth['D']).reshape(-1, 2)
        rays = np.hstack([n, np.ones((n.shape[0], 1))]).reshape(-1, 1, 3)
        back, _ = cv2.fisheye.projectPoints(rays, zero, zero, cal.intrinsics, cal.distortion)
    else:
        crit = (cv2.TERM_CRITERIA_COUNT, 40, 0)
        n = cv2.undistortPointsIter(px, truth['K'], truth['D'], None, None, crit).reshape(-1, 2)
        rays = np.hstack([n, np.ones((n.shape[0], 1))])
        back, _ = cv2.projectPoints(rays, zero, zero, cal.intrinsics, cal.distortion)
    e = np.linalg.norm(back.reshape(-1, 2) - px.reshape(-1, 2), axis=1)
    return float(e.max()), float(np.sqrt((e ** 2).mean()))


def fisheye_default_flags(images, board, truth):
    """The node's default fisheye flags (0), for the record."""
    cal = MonoCalibrator([board], PINHOLE_FLAGS, 0, checkerboard_flags=CB_FLAGS)
    cal.set_cammodel(CAMERA_MODEL.FISHEYE)
    try:
        cal.cal(images)
    except Exception as e:  # the calibrator raises cv2.error and its own exceptions
        return {'error': str(e)}
    K = cal.intrinsics
    out = {'fx': float(K[0, 0]), 'fy': float(K[1, 1]), 'cx': float(K[0, 2]), 'cy': float(K[1, 2]),
           'fx_rel_error': abs(K[0, 0] - truth['K'][0, 0]) / truth['K'][0, 0]}
    print('  (with the node\'s default fisheye flags, 0: fx %.2f fy %.2f cx %.2f cy %.2f, fx %.1f %% off)' %
          (out['fx'], out['fy'], out['cx'], out['cy'], 100 * out['fx_rel_error']))
    return out


def detect(calibrator, images):
    """The calibrator's own detection (get_corners, as its cal() does): [(corners, board)]."""
    out = []
    for img in images:
        ok, corners, _, board = calibrator.get_corners(img)
        out.append((corners, board) if ok else None)
    return out


def mono_case(checks, label, directory, n, fisheye):
    t0 = time.time()
    board = ChessboardInfo('chessboard', 8, 6, 0.06)
    cal = MonoCalibrator([board], PINHOLE_FLAGS, FISHEYE_FLAGS, checkerboard_flags=CB_FLAGS)
    if fisheye:
        cal.set_cammodel(CAMERA_MODEL.FISHEYE)
    camera = 'wide' if fisheye else 'left'
    images = load_images(directory, camera, n)
    with open(os.path.join(directory, 'views.json')) as f:
        views = json.load(f)['views']
    truth = load_yaml_info(os.path.join(directory, camera + '.yaml'))
    cal.cal(images)  # camera_calibration's own: corners, cv2.calibrateCamera / cv2.fisheye.calibrate
    found = detect(cal, images)
    used = [(f, v) for f, v in zip(found, views) if f is not None]
    corners_list, used_views = [u[0] for u in used], [u[1] for u in used]
    print('%s: %d of %d views detected; calibrated as %s' % (label, len(used), n, cal.as_message().distortion_model))
    fig = {'views': n, 'detected': len(used), 'distortion_model': cal.as_message().distortion_model,
           'D': np.ravel(cal.distortion).tolist(), 'D_truth': truth['D'].tolist()}
    fig['intrinsics'] = intrinsics_checks(checks, label, cal.intrinsics, truth['K'])
    rms, worst = reprojection_rms(cal, corners_list, fisheye)
    fig['reprojection_rms_px'], fig['reprojection_max_px'] = rms, worst
    checks.check(label + '_reprojection_rms', rms < LIMITS['rms_px'], 'RMS %.4f px (max %.4f px)' % (rms, worst))
    trms, tmax = truth_error(corners_list, used_views, camera)
    fig['corners_vs_truth_rms_px'], fig['corners_vs_truth_max_px'] = trms, tmax
    print('  (the calibrator\'s corners against the true projections: RMS %.4f px, max %.4f px)' % (trms, tmax))
    agree_max, agree_rms = model_agreement(cal, truth, fisheye)
    fig['model_vs_truth_max_px'], fig['model_vs_truth_rms_px'] = agree_max, agree_rms
    print('  (the calibrated model against the true one over the image: RMS %.4f px, max %.4f px)' %
          (agree_rms, agree_max))
    if fisheye:
        fig['default_flags'] = fisheye_default_flags(images, board, truth)
    rect = [cal.undistort_points(c) for c, _ in corners_list]
    straight = board_straightness(rect, board)
    linear = [cal.linear_error(r, None, board) for r in rect]
    fig['straightness_max_px'], fig['linear_error_rms_px'] = straight, float(np.mean(linear))
    checks.check(label + '_rectified_rows_straight', straight < LIMITS['straightness_px'],
                 'max line residual %.4f px (the calibrator\'s linear_error, mean RMS %.4f px)' %
                 (straight, np.mean(linear)), time.time() - t0)
    return fig


def room_lines_straightness(room, infos_true, cal_l, cal_r):
    """The room's long straight edges, imaged by the true model and rectified with the
    calibrated one: max line residual (px) over both cameras."""
    lines = [np.array(l, dtype=np.float64) for l in room['lines_in_left_camera']]
    r_rl, _ = cv2.Rodrigues(np.array(room['right_to_left']['rvec']))
    t_rl = np.array(room['right_to_left']['t'])
    worst, count = 0.0, 0
    for side, cal, truth in (('left', cal_l, infos_true['left']), ('right', cal_r, infos_true['right'])):
        for a, b in lines:
            pts = np.array([a + s * (b - a) for s in np.linspace(0, 1, 60)])
            if side == 'right':
                pts = (pts - t_rl) @ r_rl  # left frame to right: R^T (x - t)
            pts = pts[pts[:, 2] > 0.2]
            px, _ = cv2.projectPoints(pts.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), truth['K'], truth['D'])
            px = px.reshape(-1, 2)
            inside = (px[:, 0] > 0) & (px[:, 0] < 743) & (px[:, 1] > 0) & (px[:, 1] < 479)
            if inside.sum() < 10:
                continue
            rect = cal.undistort_points(px[inside].reshape(-1, 1, 2).astype(np.float64))
            worst = max(worst, line_residual_max(rect.reshape(-1, 2)))
            count += 1
    return worst, count


def stereo_case(checks, directory, n, room_dir):
    t0 = time.time()
    board = ChessboardInfo('chessboard', 8, 6, 0.06)
    sc = StereoCalibrator([board], PINHOLE_FLAGS, FISHEYE_FLAGS, checkerboard_flags=CB_FLAGS)
    limages, rimages = load_images(directory, 'left', n), load_images(directory, 'right', n)
    infos = {s: load_yaml_info(os.path.join(directory, s + '.yaml')) for s in ('left', 'right')}
    sc.cal(limages, rimages)  # camera_calibration's own: both monos, then cv2.stereoCalibrate, stereoRectify
    fig = {'views': n}
    for side, cal in (('left', sc.l), ('right', sc.r)):
        fig[side] = {'intrinsics': intrinsics_checks(checks, 'stereo_' + side, cal.intrinsics, infos[side]['K'])}
    baseline = float(np.linalg.norm(sc.T))
    rel = abs(baseline - 0.218) / 0.218
    fig['baseline_m'] = baseline
    checks.check('stereo_baseline_within_1pct', rel < LIMITS['baseline_rel'],
                 'baseline %.5f m, truth 0.21800 m (%.3f %%)' % (baseline, 100 * rel))
    angle = math.degrees(np.linalg.norm(cv2.Rodrigues(sc.R.T @ infos['right']['R'].T)[0]))
    fig['rotation_error_deg'] = angle
    print('  right-to-left rotation against the truth: %.4f deg' % angle)
    epi, sizes, rect_l, rect_r = [], [], [], []
    for li, ri in zip(limages, rimages):
        e = sc.epipolar_error_from_images(li, ri)  # the calibrator's own, on its rectified corners
        if e is None:
            continue
        epi.append(e)
        sizes.append(sc.chessboard_size_from_images(li, ri))
        rect_l.append(sc.l.undistort_points(sc.downsample_and_detect(li)[1]))
        rect_r.append(sc.r.undistort_points(sc.downsample_and_detect(ri)[1]))
    epi_rms = float(np.sqrt(np.mean(np.square(epi))))
    fig['epipolar_rms_px'], fig['epipolar_max_view_px'] = epi_rms, float(np.max(epi))
    fig['pairs_detected'] = len(epi)
    checks.check('stereo_epipolar_error', epi_rms < LIMITS['epipolar_px'],
                 'RMS %.4f px over %d pairs (worst pair %.4f px)' % (epi_rms, len(epi), np.max(epi)))
    fig['square_size_m'] = float(np.mean(sizes))
    print('  square size from the calibrated stereo: %.5f m (truth 0.06)' % np.mean(sizes))
    for side, cal, rect in (('left', sc.l, rect_l), ('right', sc.r, rect_r)):
        corners = [f for f in detect(cal, limages if side == 'left' else rimages) if f is not None]
        rms, worst = reprojection_rms(cal, corners, False)
        fig[side]['reprojection_rms_px'] = rms
        checks.check('stereo_%s_reprojection_rms' % side, rms < LIMITS['rms_px'], 'RMS %.4f px (max %.4f px)' %
                     (rms, worst))
    straight = max(board_straightness(rect_l, board), board_straightness(rect_r, board))
    fig['rectified_rows_straightness_max_px'] = straight
    checks.check('stereo_rectified_rows_straight', straight < LIMITS['straightness_px'],
                 'max line residual %.4f px' % straight)
    with open(os.path.join(room_dir, 'room.json')) as f:
        room = json.load(f)
    worst, count = room_lines_straightness(room, infos, sc.l, sc.r)
    fig['room_lines_straightness_max_px'] = worst
    checks.check('stereo_room_edges_straight', worst < LIMITS['straightness_px'],
                 'max line residual %.4f px over %d imaged room edges' % (worst, count), time.time() - t0)
    return fig


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--rig-render', help='the rig_render executable (default: the catkin devel space\'s)')
    ap.add_argument('--views', type=int, default=20, help='checkerboard views per calibration (default 20)')
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--noise', type=float, default=1.0, help='sensor noise, grey levels (default 1.0)')
    ap.add_argument('--work', help='where the rendered views go (default: a temporary directory, removed)')
    ap.add_argument('--json', default='/tmp/calibrate_rendered.json', help='the figures (default %(default)s)')
    ap.add_argument('--xml', help='a JUnit report of the checks')
    args = ap.parse_args()
    t_start = time.time()
    rig_render = find_rig_render(args.rig_render)
    work = args.work or tempfile.mkdtemp(prefix='calibrate_rendered_')
    dirs = {k: os.path.join(work, k) for k in ('mono', 'wide', 'stereo', 'room')}
    # Two renderers at a time (CI has 2 cores).
    jobs = [('mono', 'left', []), ('wide', 'wide', []), ('stereo', 'stereo', [])]
    running = []
    for key, camera, extra in jobs:
        running.append(render(rig_render, camera, dirs[key], args.views, args.seed, args.noise, extra))
        if len(running) == 2:
            if running[0].wait() != 0:
                sys.exit('calibrate_rendered: rig_render failed')
            running.pop(0)
    room = subprocess.Popen([rig_render, 'room', '--out', dirs['room'], '--seed', str(args.seed)])
    for p in running + [room]:
        if p.wait() != 0:
            sys.exit('calibrate_rendered: rig_render failed')
    t_render = time.time() - t_start
    print('rendered in %.1f s' % t_render)
    checks, figures = Checks(), {'render_seconds': t_render, 'views': args.views, 'noise': args.noise,
                                 'limits': LIMITS}
    print('\nmono, plumb_bob (the lab pair\'s left camera):')
    figures['mono_plumb_bob'] = mono_case(checks, 'mono_plumb_bob', dirs['mono'], args.views, False)
    print('\nmono, equidistant (the wide-angle camera):')
    figures['mono_fisheye'] = mono_case(checks, 'mono_fisheye', dirs['wide'], args.views, True)
    print('\nstereo, plumb_bob (the lab pair):')
    figures['stereo'] = stereo_case(checks, dirs['stereo'], args.views, dirs['room'])
    total = time.time() - t_start
    figures['total_seconds'] = total
    failed = checks.failed()
    figures['checks'] = {name: {'ok': ok, 'message': msg} for name, ok, msg, _ in checks.cases}
    with open(args.json, 'w') as f:
        json.dump(figures, f, indent=2)
    if args.xml:
        checks.write_xml(args.xml, total)
    if not args.work:
        shutil.rmtree(work, ignore_errors=True)
    print('\n%d checks, %d failed; %.1f s in all (%.1f s rendering); figures in %s' %
          (len(checks.cases), len(failed), total, t_render, args.json))
    if failed:
        sys.exit('calibrate_rendered: FAILED: ' + ', '.join(c[0] for c in failed))


if __name__ == '__main__':
    main()
