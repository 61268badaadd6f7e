#!/usr/bin/env python3
"""The robot model against the rest of the package (scripts/test, hygiene tier).

  check_model.py URDF TELEOP_YAML CAMERAS_YAML

- every joint the bridge publishes in joint_states (waist, shoulder, elbow, neck,
  flippers, left_track_wheel, right_track_wheel) is a movable joint of the URDF, and
  it has no other movable joint (robot_state_publisher would wait for it);
- each arm joint's limits are its range in config/teleop.yaml, in radians;
- every camera frame_id of config/cameras.yaml is a link of the URDF;
- REP 120: the root link is base_footprint, config/teleop.yaml's base_frame (the
  odometry's child frame) is it, and base_link is its child, straight above it at
  the height that puts the lowest geometry of the chassis (tracks, sprockets) on
  z = 0 of base_footprint, i.e. the model does not sit in the floor or float.
Prints one line per check; exits 1 if any failed.
"""
import math
import sys
from itertools import product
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


def floats(text, n, default=0.0):
    return [float(v) for v in text.split()] if text else [default] * n


def rotation(rpy):
    """The 3x3 rotation of a URDF rpy (fixed axes x, y, z: Rz * Ry * Rx)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]]


def compose(a, b):
    """(R, t) of a then b: a * b."""
    ra, ta = a
    rb, tb = b
    r = [[sum(ra[i][k] * rb[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    t = [sum(ra[i][k] * tb[k] for k in range(3)) + ta[i] for i in range(3)]
    return r, t


def origin_of(element):
    o = element.find('origin') if element is not None else None
    if o is None:
        return rotation((0, 0, 0)), [0.0, 0.0, 0.0]
    return rotation(floats(o.get('rpy'), 3)), floats(o.get('xyz'), 3)


def lowest_z(robot, joints, root):
    """The lowest z, in root, of the boxes and cylinders (visual and collision) of the
    links below root through fixed joints and movable joints at 0 (the flippers level),
    and the link it belongs to."""
    children = {}
    for j in joints.values():
        children.setdefault(j.find('parent').get('link'), []).append(j)
    links = {l.get('name'): l for l in robot.findall('link')}
    best = (float('inf'), None)
    stack = [(root, (rotation((0, 0, 0)), [0.0, 0.0, 0.0]))]
    while stack:
        name, pose = stack.pop()
        for g in links[name].findall('visual') + links[name].findall('collision'):
            geo = compose(pose, origin_of(g))
            shape = g.find('geometry')
            box, cyl = shape.find('box'), shape.find('cylinder')
            if box is not None:
                hx, hy, hz = (v / 2 for v in floats(box.get('size'), 3))
                corners = list(product((-hx, hx), (-hy, hy), (-hz, hz)))
            elif cyl is not None:
                rad, half = float(cyl.get('radius')), float(cyl.get('length')) / 2
                corners = [(rad * math.cos(a), rad * math.sin(a), z)
                           for a in [k * math.pi / 180 for k in range(360)] for z in (-half, half)]
            else:
                continue
            for c in corners:
                z = sum(geo[0][2][k] * c[k] for k in range(3)) + geo[1][2]
                if z < best[0]:
                    best = (z, name)
        for j in children.get(name, []):
            stack.append((j.find('child').get('link'), compose(pose, origin_of(j))))
    return best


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
    children = {j.find('child').get('link') for j in joints.values()}
    roots = sorted(links - children)
    check(roots == ['base_footprint'], 'REP 120: the root link is base_footprint: %s' % ', '.join(roots))
    base_frame = yaml.safe_load(open(teleop)).get('base_frame')
    check(base_frame == 'base_footprint', 'REP 120: config/teleop.yaml base_frame (odom\'s child) is base_footprint: %s'
          % base_frame)
    up = [j for j in joints.values() if j.find('child').get('link') == 'base_link']
    ok = (len(up) == 1 and up[0].get('type') == 'fixed' and up[0].find('parent').get('link') == 'base_footprint')
    xyz = origin_of(up[0])[1] if up else [float('nan')] * 3
    rpy = floats(up[0].find('origin').get('rpy'), 3) if up and up[0].find('origin') is not None else [0.0] * 3
    check(ok and abs(xyz[0]) < 1e-9 and abs(xyz[1]) < 1e-9 and xyz[2] > 0 and max(abs(v) for v in rpy) < 1e-9,
          'REP 120: base_link is a fixed child of base_footprint, straight above it: z = %.3f m' % xyz[2])
    if 'base_footprint' in links:
        low, where = lowest_z(robot, joints, 'base_footprint')
        check(abs(low) < 1e-3, 'REP 120: the lowest geometry (%s) is on the ground: z = %+.4f m in base_footprint'
              % (where, low))
    ids = sorted(set(frame_ids(yaml.safe_load(open(cameras)))))
    missing = [f for f in ids if f not in links]
    check(ids and not missing, 'camera frame_ids are links: %s%s' % (
        ', '.join(ids), (' (missing: %s)' % ', '.join(missing)) if missing else ''))
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
