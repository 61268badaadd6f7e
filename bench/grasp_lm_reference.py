#!/usr/bin/python3
"""The reference Levenberg-Marquardt for bench/grasp: the same 7-15-10-4 network, data,
split and initial weights (exported by `grasp_bench lm-export`), trained by
scipy.optimize.least_squares(method='lm') (MINPACK's lmder) on the training part's
squared error. Writes DIR/reference.csv: one row per iteration (epoch), with the
training and validation MSE on the normalised targets and the elapsed time, and stops
where our trainer does (training MSE <= 5e-7) or after --epochs.

    bench/grasp_lm_reference.py DIR [--epochs N]

Needs Debian's python3-numpy and python3-scipy (scripts/setup installs them).
"""
import argparse
import sys
import time

import numpy as np
from scipy.optimize import least_squares


class Mlp:
    """tanh hidden layers, linear output; parameters as the C++ Mlp::params(): per
    layer, W column-major, then b."""

    def __init__(self, sizes):
        self.sizes = sizes
        self.shapes = [(sizes[i + 1], sizes[i]) for i in range(len(sizes) - 1)]

    def unpack(self, p):
        layers, o = [], 0
        for rows, cols in self.shapes:
            w = p[o:o + rows * cols].reshape((cols, rows)).T
            o += rows * cols
            b = p[o:o + rows]
            o += rows
            layers.append((w, b))
        return layers

    def forward(self, p, x):
        """x: samples x inputs. Returns every layer's activations (samples x units)."""
        a = [x]
        layers = self.unpack(p)
        for i, (w, b) in enumerate(layers):
            z = a[-1] @ w.T + b
            a.append(np.tanh(z) if i + 1 < len(layers) else z)
        return a

    def jacobian(self, p, x):
        """d y / d p as (samples * outputs) x params, row s * outputs + k."""
        layers = self.unpack(p)
        a = self.forward(p, x)
        n, outputs = x.shape[0], self.sizes[-1]
        j = np.zeros((n, outputs, p.size))
        offsets, o = [], 0
        for rows, cols in self.shapes:
            offsets.append(o)
            o += rows * cols + rows
        for k in range(outputs):
            delta = np.zeros((n, outputs))
            delta[:, k] = 1.0
            for li in range(len(layers) - 1, -1, -1):
                w, _ = layers[li]
                rows, cols = w.shape
                inp = a[li]
                # W column-major: index c * rows + r holds W[r, c]; d y / d W[r, c] = delta_r in_c.
                j[:, k, offsets[li]:offsets[li] + rows * cols] = (inp[:, :, None] * delta[:, None, :]).reshape(
                    n, rows * cols)
                j[:, k, offsets[li] + rows * cols:offsets[li] + rows * cols + rows] = delta
                if li > 0:
                    delta = (delta @ w) * (1.0 - a[li] ** 2)
        return j.reshape(n * outputs, p.size)


class GoalMet(Exception):
    pass


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("--epochs", type=int, default=1000)
    ap.add_argument("--goal", type=float, default=5e-7)
    args = ap.parse_args()
    d = args.dir
    sizes = [int(v) for v in open(f"{d}/sizes.txt").read().split()]
    x = np.loadtxt(f"{d}/x.txt", ndmin=2)
    t = np.loadtxt(f"{d}/t.txt", ndmin=2)
    split = [np.array(line.split(), dtype=int) for line in open(f"{d}/split.txt").read().splitlines()]
    p0 = np.loadtxt(f"{d}/init.txt")
    net = Mlp(sizes)
    tr, va = split[0], split[1]
    xt, tt, xv, tv = x[tr], t[tr], x[va], t[va]

    def residuals(p):
        return (net.forward(p, xt)[-1] - tt).reshape(-1)

    def mse(p, xs, ts):
        return float(np.mean((net.forward(p, xs)[-1] - ts) ** 2))

    rows = []
    start = time.perf_counter()
    last = [None]
    jac_seconds = [0.0]

    def jac(p):
        # lmder asks for the Jacobian once per accepted iterate: that is an epoch.
        # (least_squares also asks once at x0 to check the shape: not an epoch.)
        t0 = time.perf_counter()
        if last[0] is not None and np.array_equal(p, last[0]):
            return net.jacobian(p, xt)
        last[0] = p.copy()
        train = mse(p, xt, tt)
        rows.append((len(rows), train, mse(p, xv, tv), time.perf_counter() - start))
        if len(rows) % 25 == 1:
            print(f"  scipy lm epoch {len(rows) - 1:4d}: training MSE {train:.4e}", file=sys.stderr, flush=True)
        if train <= args.goal or len(rows) > args.epochs:
            raise GoalMet()
        j = net.jacobian(p, xt)
        jac_seconds[0] += time.perf_counter() - t0
        return j

    reason = "converged (MINPACK's tolerances)"
    try:
        r = least_squares(residuals, p0, jac=jac, method="lm", x_scale=1.0, ftol=1e-15, xtol=1e-15, gtol=1e-15,
                          max_nfev=100 * args.epochs)
        p = r.x
        rows.append((len(rows), mse(p, xt, tt), mse(p, xv, tv), time.perf_counter() - start))
        reason = r.message
    except GoalMet:
        reason = "goal met" if rows[-1][1] <= args.goal else f"{args.epochs} epochs"
    with open(f"{d}/reference.csv", "w") as f:
        f.write("epoch,train_mse,val_mse,seconds\n")
        for e, a, b, s in rows:
            f.write(f"{e},{a:.10g},{b:.10g},{s:.6f}\n")
    import scipy
    epochs = max(1, len(rows) - 1)
    print(f"scipy {scipy.__version__} least_squares(method='lm'): {len(rows) - 1} epochs ({reason}), "
          f"{rows[-1][3]:.2f} s, of which {jac_seconds[0]:.2f} s in this script's numpy Jacobian and MSEs "
          f"({1e3 * (rows[-1][3] - jac_seconds[0]) / epochs:.1f} ms per epoch without them)")


if __name__ == "__main__":
    main()
