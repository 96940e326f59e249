"""The numpy reference of the speed benchmarks (compare_numpy.py, end_to_end.py): OADEV and
MDEV on octave taus, per-tau slices of the phase x = tau0 * cumsum(y - mean y).
OADEV: sigma^2 = sum (x[i+2m] - 2 x[i+m] + x[i])^2 / (2 m^2 tau0^2 (N - 2m)) (IEEE 1139);
MDEV: the same second differences summed over m consecutive i, / (2 m^4 tau0^2 (N - 3m + 1)).
"""
import numpy as np


def octave(nx, stop):
    """Averaging factors 1, 2, 4, ... up to nx / stop."""
    m, out = 1, []
    while m <= nx // stop:
        out.append(m)
        m *= 2
    return out


def phase(y, tau0):
    return np.concatenate(([0.0], np.cumsum(y - y.mean()))) * tau0


def oadev(x, m, tau0):
    d = x[2 * m:] - 2 * x[m:-m] + x[:-2 * m]
    return np.sqrt(np.sum(d * d) / (2 * m * m * tau0 * tau0 * len(d)))


def mdev(x, m, tau0):
    d = x[2 * m:] - 2 * x[m:-m] + x[:-2 * m]
    c = np.concatenate(([0.0], np.cumsum(d)))
    v = c[m:] - c[:-m]
    return np.sqrt(np.sum(v * v) / (2 * m ** 4 * tau0 * tau0 * len(v)))
