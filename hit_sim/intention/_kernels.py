"""Compiled inner loops of the trackers (numba).

A tracker update is a few thousand floating-point operations on arrays of a few hundred
entries, run 30 times a simulated second: numpy's per-call cost, not the arithmetic,
would dominate. These kernels run the same arithmetic as loops compiled by numba
(``cache=True``: compiled once per installation, then loaded from ``__pycache__``).

They take the random numbers as arguments, so every draw still comes from the tracker's
own ``np.random.Generator``, in the same order. They do not check shapes (numba does not
bound-check): their callers do. Division follows numpy's rules (``error_model="numpy"``).
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, error_model="numpy")
def mutate_into(intent: np.ndarray, u: np.ndarray, p: float, k: int, out: np.ndarray) -> None:
    """Eq. 2 with alpha = 1 - p on intention indices: entry n switches when ``u[n] < p`` to
    the intention ``(g + s) mod k``, ``s = 1 + min(floor(u[n] (k - 1) / p), k - 2)``, i.e. one
    of the other k - 1 drawn uniformly (``u[n] / p`` is uniform given the switch)."""
    scale = (k - 1) / p if p > 0.0 else 0.0
    for n in range(intent.shape[0]):
        g = intent[n]
        if k > 1 and u[n] < p:
            g = (g + 1 + min(int(u[n] * scale), k - 2)) % k
        out[n] = g


@numba.njit(cache=True, error_model="numpy")
def mutate_weighted_into(intent: np.ndarray, u: np.ndarray, p: float, weights: np.ndarray, out: np.ndarray) -> None:
    """Eq. 2 generalised: entry n switches when ``u[n] < p`` to another intention j with probability
    ``weights[g, j] / sum_{l != g} weights[g, l]`` (g its intention; ``weights`` (k, k) >= 0, its
    diagonal unused). The others are taken in the order (g + 1) mod k, (g + 2) mod k, ... and
    ``x = u[n] (k - 1) / p``, uniform on [0, k - 1) given the switch, picks the first whose
    cumulative weight, scaled to k - 1, exceeds it: with equal weights exactly :func:`mutate_into`."""
    k = weights.shape[0]
    scale = (k - 1) / p if p > 0.0 else 0.0
    for n in range(intent.shape[0]):
        g = intent[n]
        if k > 1 and u[n] < p:
            x = u[n] * scale
            total = 0.0
            for s in range(1, k):
                total += weights[g, (g + s) % k]
            cum = 0.0
            pick = k - 1
            for s in range(1, k):
                cum += weights[g, (g + s) % k]
                if x < (k - 1) * cum / total:
                    pick = s
                    break
            g = (g + pick) % k
        out[n] = g


@numba.njit(cache=True, error_model="numpy")
def mif_step(buf: np.ndarray, intent: np.ndarray, u: np.ndarray, boxes: np.ndarray, p: float,
             tau: float, extra_lo: int, extra_count: int, min_step: float, use_weights: bool,
             new_intent: np.ndarray, prob: np.ndarray) -> None:
    """One MIF update (mutation, ILM prediction, weighting, resampling); see ``mif.py``.

    Args:
        buf: (T_f + 1, 3) wrist window x_0 .. x_{T_f}, oldest first [m].
        intent: (N,) particle intentions before the update.
        u: (N, 6) uniforms: mutation, goal sample (3), extra ILM steps, resampling.
        boxes: (k, 6) per intention the goal box's low corner (3) and extent (3) [m].
        p: mutation probability; tau: weight temperature [1/m].
        extra_lo, extra_count: the extra ILM steps are ``extra_lo + floor(u * extra_count)``.
        min_step: floor on the window's mean step length [m/sample].
        use_weights: probabilities from the weight mass per intention (else the particle
            share after resampling).
        new_intent: (N,) out, the resampled intentions; prob: (k,) out, the probabilities.
    """
    n_part = intent.shape[0]
    k = boxes.shape[0]
    window = buf.shape[0] - 1
    sx, sy, sz = buf[0, 0], buf[0, 1], buf[0, 2]
    # Window's average speed v̄ [m/sample]; a_t = x_0 - x_t for the compared points.
    total = 0.0
    a = np.empty((window, 3))
    for t in range(window):
        dx = buf[t + 1, 0] - buf[t, 0]
        dy = buf[t + 1, 1] - buf[t, 1]
        dz = buf[t + 1, 2] - buf[t, 2]
        total += math.sqrt(dx * dx + dy * dy + dz * dz)
        a[t, 0] = sx - buf[t + 1, 0]
        a[t, 1] = sy - buf[t + 1, 1]
        a[t, 2] = sz - buf[t + 1, 2]
    v_mean = max(total / window, min_step)
    mutated = np.empty(n_part, dtype=intent.dtype)
    mutate_into(intent, u[:, 0], p, k, mutated)
    logw = np.empty(n_part)
    scale = -tau / window  # -tau * AOE, AOE = mean distance [m]
    best = -np.inf
    for n in range(n_part):
        g = mutated[n]
        # ILM goal sample inside the box, relative to the window's start: goal - x_0.
        ex = boxes[g, 0] - sx + boxes[g, 3] * u[n, 1]
        ey = boxes[g, 1] - sy + boxes[g, 4] * u[n, 2]
        ez = boxes[g, 2] - sz + boxes[g, 5] * u[n, 3]
        steps = math.floor(math.sqrt(ex * ex + ey * ey + ez * ez) / v_mean) + extra_lo \
            + math.floor(u[n, 4] * extra_count)
        inv_steps = 1.0 / steps
        aoe = 0.0
        for t in range(window):
            f = min((t + 1) * inv_steps, 1.0)  # share of the way to the goal at step t + 1
            qx = a[t, 0] + f * ex  # prediction - observation
            qy = a[t, 1] + f * ey
            qz = a[t, 2] + f * ez
            aoe += math.sqrt(qx * qx + qy * qy + qz * qz)
        logw[n] = aoe * scale
        best = max(best, logw[n])
    cum = np.empty(n_part)
    acc = 0.0
    for j in range(k):
        prob[j] = 0.0
    for n in range(n_part):
        w = math.exp(logw[n] - best)
        acc += w
        cum[n] = acc
        if use_weights:  # weight mass per intention
            prob[mutated[n]] += w
    # Multinomial resampling: the first particle whose cumulative weight reaches u * total.
    for n in range(n_part):
        target = u[n, 5] * (1.0 - 1e-12) * acc
        lo, hi = 0, n_part
        while lo < hi:
            mid = (lo + hi) // 2
            if cum[mid] < target:
                lo = mid + 1
            else:
                hi = mid
        new_intent[n] = mutated[min(lo, n_part - 1)]
    if not use_weights:  # particle share after resampling
        for n in range(n_part):
            prob[new_intent[n]] += 1.0
    norm = 0.0
    for j in range(k):
        norm += prob[j]
    for j in range(k):
        prob[j] /= norm


@numba.njit(cache=True, error_model="numpy")
def gilm_sq_errors(hist: np.ndarray, lo: np.ndarray, hi: np.ndarray, centers: np.ndarray,
                   nearest: bool, tcp: np.ndarray, fr_radius: float, n: int, min_step: float,
                   out: np.ndarray) -> None:
    """Squared prediction errors of the Gaussian ILM (Eq. 12; see ``gilm.py``) per goal.

    ``hit_sim.intention.gilm.gilm_sq_errors_reference`` is the same in numpy.

    Args:
        hist: (T, 3) wrist history, oldest first [m]; the last ``n`` transitions are scored
            and d̃ is the mean step over all T - 1 (floored at ``min_step``).
        lo, hi, centers: (k, 3) region boxes and centres [m]; ``nearest``: the goal point is the
            box point nearest to x_t (else the centre).
        tcp: (T, 3) TCP positions aligned with the history, or (0, 3) for no FR goal.
        fr_radius: radius of the FR ball around the TCP [m].
        out: (k,) or (k + 1,) sum over the scored transitions of |x_{t+1} - mean_t|^2 [m^2].
    """
    n_hist = hist.shape[0]
    k = centers.shape[0]
    total = 0.0
    for t in range(n_hist - 1):
        dx = hist[t + 1, 0] - hist[t, 0]
        dy = hist[t + 1, 1] - hist[t, 1]
        dz = hist[t + 1, 2] - hist[t, 2]
        total += math.sqrt(dx * dx + dy * dy + dz * dz)
    d_mean = max(total / (n_hist - 1), min_step)
    with_fr = tcp.shape[0] > 0
    goal = np.empty(3)
    for j in range(k + with_fr):
        sq = 0.0
        for s in range(n_hist - n - 1, n_hist - 1):
            px, py, pz = hist[s, 0], hist[s, 1], hist[s, 2]
            if j < k:
                for c in range(3):
                    if nearest:
                        goal[c] = min(max(hist[s, c], lo[j, c]), hi[j, c])
                    else:
                        goal[c] = centers[j, c]
                inside = False
            else:
                # FR: the nearest point of the ball around the TCP; inside it the hand moves with
                # the end effector (predicted step = the TCP's step).
                ox, oy, oz = px - tcp[s, 0], py - tcp[s, 1], pz - tcp[s, 2]
                r = math.sqrt(ox * ox + oy * oy + oz * oz)
                inside = r <= fr_radius
                if r > 0.0:
                    goal[0] = tcp[s, 0] + fr_radius * (ox / r)
                    goal[1] = tcp[s, 1] + fr_radius * (oy / r)
                    goal[2] = tcp[s, 2] + fr_radius * (oz / r)
                else:
                    goal[0], goal[1], goal[2] = tcp[s, 0], tcp[s, 1], tcp[s, 2]
            if inside:
                mx = px + (tcp[s + 1, 0] - tcp[s, 0])
                my = py + (tcp[s + 1, 1] - tcp[s, 1])
                mz = pz + (tcp[s + 1, 2] - tcp[s, 2])
            else:
                vx, vy, vz = goal[0] - px, goal[1] - py, goal[2] - pz
                dist = math.sqrt(vx * vx + vy * vy + vz * vz)
                if dist > 0.0:
                    step = min(d_mean, dist)
                    mx, my, mz = px + step * (vx / dist), py + step * (vy / dist), pz + step * (vz / dist)
                else:
                    mx, my, mz = px, py, pz
            ex = hist[s + 1, 0] - mx
            ey = hist[s + 1, 1] - my
            ez = hist[s + 1, 2] - mz
            sq += ex * ex + ey * ey + ez * ez
        out[j] = sq
