#!/usr/bin/env python3
"""The robot model against the rest of the package (scripts/test, hygiene tier).

  check_model.py URDF TELEOP_YAML CAMERAS_YAML

- every joint the bridge publishes in joint_states (waist, shoulder, elbow, neck,
  flippers, left_track_wheel, right_track_wheel) is a movable joint of the URDF, and
  it has no other movable joint (robot_state_publisher would wait for it);
- each arm joint's limits are its range in config/teleop.yaml, in radians;
- every camera frame_id of config/cameras.yaml is a link of the URDF.
Prints one line per check; exits 1 if any failed.
"""
import math
import sys
import xml.etree.ElementTree as ET

import yaml

JOINT_STATES = ['waist', 'shoulder', 'elbow', 'neck', 'flippers', 'left_track_wheel', 'right_track_wheel']


def frame_ids(node):
    if isinstance(node, dict):
        for k, v in node.items():
            if k == 'frame_id' and isinstance(v, str):
                yield v
            else:
                yield from frame_ids(v)
    elif isinstance(node, list):
        for v in node:
            yield from frame_ids(v)


def main():
    urdf, teleop, cameras = sys.argv[1:4]
    robot = ET.parse(urdf).getroot()
    links = {l.get('name') for l in robot.findall('link')}
    joints = {j.get('name'): j for j in robot.findall('joint')}
    movable = {n for n, j in joints.items() if j.get('type') != 'fixed'}
    failures = []

    def check(ok, what):
        print('  %-4s %s' % ('ok' if ok else 'FAIL', what))
        if not ok:
            failures.append(what)

    check(movable == set(JOINT_STATES), 'movable joints are joint_states\' names: %s' % ', '.join(sorted(movable)))
    cfg = yaml.safe_load(open(teleop)).get('joints', {})
    for name, j in sorted(cfg.items()):
        lo = math.radians(min(j['deg_at_min'], j['deg_at_max']))
        hi = math.radians(max(j['deg_at_min'], j['deg_at_max']))
        lim = joints[name].find('limit') if name in joints else None
        got = (float(lim.get('lower')), float(lim.get('upper'))) if lim is not None else (float('nan'),) * 2
        check(abs(got[0] - lo) < 1e-3 and abs(got[1] - hi) < 1e-3,
              '%s limits %.4f..%.4f rad = config/teleop.yaml %.4f..%.4f' % (name, got[0], got[1], lo, hi))
    ids = sorted(set(frame_ids(yaml.safe_load(open(cameras)))))
    missing = [f for f in ids if f not in links]
    check(ids and not missing, 'camera frame_ids are links: %s%s' % (
        ', '.join(ids), (' (missing: %s)' % ', '.join(missing)) if missing else ''))
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
