#!/usr/bin/python3
"""A picture of a link test run (test/link/run_link_test): capture-to-received latency
of every decoded frame of the four streams, and cmd_vel's latency at the mock over
UDPROS and over TCP, over time, with the link profiles shaded.

  plot_latency.py DIR PNG
"""
import os
import sys

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import analyze  # noqa: E402

COLOURS = {'clear': '#ffffff', 'good': '#e8f4e8', 'poor': '#fbeee0', 'good_before': '#e8f4e8',
           'outage': '#f4c7c7', 'good_after': '#e8f4e8', 'raw': '#e8e8f8'}


def main():
    d, png = sys.argv[1], sys.argv[2]
    phases = analyze.read_phases(os.path.join(d, 'phases.txt'))
    if not phases:
        sys.exit('plot_latency: no phases in %s' % d)
    t0 = min(p[1] for p in phases.values())
    frames = [r for r in analyze.read_csv(os.path.join(d, 'video.csv')) if len(r) >= 5]
    cmds = analyze.read_csv(os.path.join(d, 'cmd_vel.csv'))
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True)
    for ax in (ax1, ax2):
        for k, (name, (_, a, b)) in enumerate(sorted(phases.items(), key=lambda kv: kv[1][1])):
            ax.axvspan(a - t0, b - t0, color=COLOURS.get(name, '#f0f0f0'), zorder=0)
            if ax is ax1:  # short phases side by side: every other label one line higher
                lift = 0.06 if b - a < 8 and k % 2 else 0.0
                ax.text((a + b) / 2 - t0, 1.0 + lift, name.replace('_', ' '), ha='center', va='bottom', fontsize=8,
                        transform=ax.get_xaxis_transform())
    for i, cam in enumerate(analyze.CAMERAS):
        fs = [f for f in frames if int(f[0]) == i and f[2] >= t0 - 5]
        ax1.plot([f[2] - t0 for f in fs], [(f[2] - f[1]) * 1000 for f in fs], '.', ms=3, label=cam)
    ax1.set_ylabel('video: capture -> received (ms)')
    ax1.set_yscale('log')
    ax1.legend(loc='upper left', fontsize=8, ncol=4)
    for name, path, colour in (('UDPROS', 'mock.csv', 'tab:blue'), ('TCP', 'mock_tcp.csv', 'tab:red')):
        delivered = analyze.deliveries(cmds, analyze.records(os.path.join(d, path)))
        pts = [(t - t0, delivered[int(k)] * 1000) for k, t, v in cmds if int(k) in delivered and t >= t0 - 5]
        ax2.plot([p[0] for p in pts], [p[1] for p in pts], '.', ms=3, color=colour, label='cmd_vel over ' + name)
    ax2.set_ylabel('cmd_vel -> mock (ms)')
    ax2.set_yscale('log')
    ax2.set_xlabel('s')
    ax2.set_xlim(-2, max(p[2] for p in phases.values()) - t0 + 2)  # the timeline only
    ax2.legend(loc='upper left', fontsize=8)
    fig.suptitle('Link test: latency through the profiles (good 20 Mbit/s 5 ms 0.5 %, poor 6 Mbit/s 30 ms 3 %, 2 s outage)',
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    print('plot_latency: %s' % png)


if __name__ == '__main__':
    main()
