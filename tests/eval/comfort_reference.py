#!/usr/bin/env python3
"""An independent implementation of eval/comfort.h's terms (plain Python, no numpy), for the values
tests/eval/comfort_test.cc expects. Prints the terms of the test trajectories."""
import math


def savgol(f, dt):
    """First and second derivatives from the least-squares quadratic over the 5 nearest points."""
    n, d1, d2 = len(f), [], []
    for i in range(n):
        lo = min(max(i - 2, 0), max(0, n - 5))
        us = list(range(lo - i, min(n, lo + 5) - i))
        fs = f[lo:lo + len(us)]
        s = [sum(u ** k for u in us) for k in range(5)]
        m = [[s[r], s[r + 1], s[r + 2], sum(v * u ** r for u, v in zip(us, fs))] for r in range(3)]
        for c in range(3):
            p = max(range(c, 3), key=lambda r: abs(m[r][c]))
            m[c], m[p] = m[p], m[c]
            for r in range(3):
                if r != c:
                    k = m[r][c] / m[c][c]
                    m[r] = [m[r][q] - k * m[c][q] for q in range(4)]
        d1.append(m[1][3] / m[1][1] / dt)
        d2.append(2 * m[2][3] / m[2][2] / dt / dt)
    return d1, d2


def terms(points):
    x = [0.0] + [p[0] for p in points]
    y = [0.0] + [p[1] for p in points]
    vx, ax = savgol(x, 0.5)
    vy, ay = savgol(y, 0.5)
    h, heading, lon, lat = 0.0, [], [], []
    for i in range(len(x)):
        if math.hypot(vx[i], vy[i]) >= 0.2:
            h += math.remainder(math.atan2(vy[i], vx[i]) - h, 2 * math.pi)
        heading.append(h)
        lon.append(ax[i] * math.cos(h) + ay[i] * math.sin(h))
        lat.append(-ax[i] * math.sin(h) + ay[i] * math.cos(h))
    yaw_rate, yaw_accel = savgol(heading, 0.5)
    jx, _ = savgol(ax, 0.5)
    jy, _ = savgol(ay, 0.5)
    lon_jerk, _ = savgol(lon, 0.5)
    return [min(lon), max(lon), max(map(abs, lat)), max(math.hypot(a, b) for a, b in zip(jx, jy)),
            max(map(abs, lon_jerk)), max(map(abs, yaw_rate)), max(map(abs, yaw_accel))]


def circle(v, r, n=12):
    w = v / r
    return [(r * math.sin(w * 0.5 * (i + 1)), r * (1 - math.cos(w * 0.5 * (i + 1)))) for i in range(n)]


if __name__ == "__main__":
    for name, pts in [("circle 10 m/s, 50 m", circle(10, 50)), ("circle 12 m/s, 20 m", circle(12, 20)),
                      ("offset 2 m", [(i + 1.0, 2.0) for i in range(12)])]:
        print(name, " ".join(f"{t:.6f}" for t in terms(pts)))
