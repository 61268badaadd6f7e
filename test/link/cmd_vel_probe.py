#!/usr/bin/env python3
"""The operator's cmd_vel stream for the link test: a Twist at --rate Hz, each with
a different linear.x, logged with its publish time so that the mock robot's record
tells when the control packet carrying it arrived.

  cmd_vel_probe.py --log FILE [--rate 10] [--duration 120] [--wait 90]

linear.x cycles through 100 values, 0.210 + 0.002 k m/s (144 API units apart with the
default scale, all above the 0.2 m/s floor and below saturation), so consecutive
commands always differ (the bridge sends each at once) and a packet names its command
for 10 s. The log has one line per message: index, time.time() just before publish(),
linear.x. Waits up to --wait s for the bridge to subscribe, then prints
"cmd_vel_probe: connected" and publishes for --duration s (at most 1800) or until
SIGINT/SIGTERM.
"""
import argparse
import os
import signal
import sys
import time

import rospy
from geometry_msgs.msg import Twist

CYCLE = 100


def speed(k):
    return 0.210 + 0.002 * (k % CYCLE)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--log', required=True)
    parser.add_argument('--rate', type=float, default=10.0)
    parser.add_argument('--duration', type=float, default=120.0)
    parser.add_argument('--wait', type=float, default=90.0)
    args = parser.parse_args(rospy.myargv()[1:])
    if not (0 < args.rate <= 100 and 0 < args.duration <= 1800 and 0 < args.wait <= 600):
        sys.exit('cmd_vel_probe: rate in (0, 100] Hz, duration in (0, 1800] s, wait in (0, 600] s')
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    rospy.init_node('cmd_vel_probe', disable_signals=True)
    pub = rospy.Publisher('cmd_vel', Twist, queue_size=100, tcp_nodelay=True)
    deadline = time.time() + args.wait
    while pub.get_num_connections() == 0:
        if time.time() > deadline:
            sys.exit('cmd_vel_probe: nobody subscribed to cmd_vel within %.0f s' % args.wait)
        time.sleep(0.05)
    print('cmd_vel_probe: connected', flush=True)
    msg = Twist()
    start = time.time()
    count = int(args.duration * args.rate)
    published = 0
    with open(args.log, 'w') as log:
        for k in range(count):
            if stop:
                break
            target = start + k / args.rate
            while not stop:
                left = target - time.time()
                if left <= 0:
                    break
                time.sleep(min(left, 0.01))
            msg.linear.x = speed(k)
            t = time.time()
            pub.publish(msg)
            log.write('%d,%.6f,%.4f\n' % (k, t, msg.linear.x))
            log.flush()
            published += 1
    print('cmd_vel_probe: %d messages published' % published, flush=True)
    # No orderly unregistration: under emulation rospy's takes seconds, and the
    # master may be gone already.
    os._exit(0)


if __name__ == '__main__':
    sys.exit(main())
