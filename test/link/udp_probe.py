#!/usr/bin/env python3
"""Numbered UDP datagrams through the emulated link: one-way delay, loss, reordering.

  udp_probe.py recv --bind 10.99.0.1 --port 9000 [--timeout 30]
  udp_probe.py send --to 10.99.0.1 --port 9000 --count 1000 --interval 0.001 [--size 200]

Both ends must share a clock (two network namespaces of one machine). The receiver
stops at the sender's end marker or after --timeout s and prints one line of JSON:
received, lost, reordered (datagrams that arrived after a higher number), the delay's
p50/p99/max in ms. Bounded: count <= 100000, interval >= 0.0001 s, timeout <= 600 s.
"""
import argparse
import json
import socket
import struct
import sys
import time

HEADER = struct.Struct('!Id')  # number, send time (time.time())
END = 0xFFFFFFFF


def percentile(values, p):
    if not values:
        return float('nan')
    s = sorted(values)
    return s[min(len(s) - 1, int(round(p / 100.0 * (len(s) - 1))))]


def recv(args):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((args.bind, args.port))
    deadline = time.time() + args.timeout
    delays, seen, highest, reordered, sent = [], set(), -1, 0, None
    print('udp_probe: listening', flush=True)
    while time.time() < deadline:
        sock.settimeout(max(0.01, deadline - time.time()))
        try:
            data = sock.recv(65536)
        except socket.timeout:
            break
        now = time.time()
        number, t = HEADER.unpack_from(data)
        if number == END:
            sent = int(t)
            break
        if number in seen:
            continue
        seen.add(number)
        delays.append((now - t) * 1000.0)
        if number < highest:
            reordered += 1
        highest = max(highest, number)
    total = sent if sent is not None else highest + 1
    print(json.dumps({'sent': total, 'received': len(seen), 'lost': total - len(seen),
                      'loss_percent': 100.0 * (total - len(seen)) / max(total, 1), 'reordered': reordered,
                      'delay_p50_ms': percentile(delays, 50), 'delay_p99_ms': percentile(delays, 99),
                      'delay_max_ms': max(delays) if delays else float('nan'), 'end_marker': sent is not None}))
    return 0


def send(args):
    if not (1 <= args.count <= 100000 and args.interval >= 0.0001 and 12 <= args.size <= 1400):
        sys.exit('udp_probe: count 1..100000, interval >= 0.0001 s, size 12..1400')
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    pad = b'\0' * (args.size - HEADER.size)
    start = time.time()
    for i in range(args.count):
        target = start + i * args.interval
        while time.time() < target:
            time.sleep(max(0.0, min(0.001, target - time.time())))
        sock.sendto(HEADER.pack(i, time.time()) + pad, (args.to, args.port))
    time.sleep(0.5)  # let the last ones through the delay line
    for _ in range(20):  # the end marker may be lost too
        sock.sendto(HEADER.pack(END, float(args.count)) + pad, (args.to, args.port))
        time.sleep(0.01)
    return 0


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest='mode', required=True)
    r = sub.add_parser('recv')
    r.add_argument('--bind', required=True)
    r.add_argument('--port', type=int, default=9000)
    r.add_argument('--timeout', type=float, default=30.0)
    s = sub.add_parser('send')
    s.add_argument('--to', required=True)
    s.add_argument('--port', type=int, default=9000)
    s.add_argument('--count', type=int, default=1000)
    s.add_argument('--interval', type=float, default=0.001)
    s.add_argument('--size', type=int, default=200)
    args = parser.parse_args()
    if args.mode == 'recv':
        args.timeout = min(max(args.timeout, 0.1), 600.0)
        return recv(args)
    return send(args)


if __name__ == '__main__':
    sys.exit(main())
