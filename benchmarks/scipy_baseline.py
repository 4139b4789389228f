"""The user's alternative to dsm-jax: the half-sine DSM solved as a careful scipy user would.

Event-driven `scipy.integrate.solve_ivp` RK45 at rtol 1e-6, the approach of the paper
(MODEL.md 2.1-2.4), written for speed rather than generality:

- the fragmenting structure is tabulated once per case as polynomials in the crushed length
  `s` between its breakpoints (segment bounds, table nodes, component contacts): `mu` and
  `P_c` linear, the rigid mass quadratic, so that the right-hand side is a few float
  operations and every jump or kink is the end of a piece;
- one `solve_ivp` per piece, ended by the next breakpoint (a terminal event), the rear
  part's stop (`v = 0`) and, in a hard impact, the end of a running pulse (the piece's end
  time: the pulse ends are known once the contacts are);
- the half-sine pulses are closed-form functions of time, added to the force on the grid
  (soft impact) or to the load on the target (hard impact).

Half-sine components with the paper's offset stacking (`x_plas`) only: the benchmarks' cases.
Takes the plain-dict case of `dsm_reference.sharp.sharp_simulate` (SI units) and agrees with
it to the tolerance (tests/test_scipy_baseline.py).
"""

import math

import numpy as np
from scipy.integrate import solve_ivp

__all__ = ["scipy_force"]


def _pieces(case):
    """Breakpoints `b` [m] and per piece `[b_k, b_k+1)` the coefficients of
    `mu = mu0 + mu1 x` [kg/m], `P_c = p0 + p1 x` [N] and the fragmenting mass still uncrushed
    `M = m0 - x (mu0 + mu1 x / 2)` [kg], with `x = s - b_k`."""
    length = float(case["length"])
    mass_scale = float(case.get("mass_scale", 1.0))
    burst_scale = float(case.get("burst_scale", 1.0))
    segments = [tuple(map(float, sg)) for sg in case["segments"]]
    nodes, mu_nodes, pc_nodes = (
        np.asarray(a, dtype=float) for a in case.get("table", ([0.0, length], [0.0, 0.0], [0.0, 0.0]))
    )
    mu_nodes, pc_nodes = mass_scale * mu_nodes, burst_scale * pc_nodes
    cuts = [0.0, length, *nodes]
    for start, end, _, _ in segments:
        cuts += [start, end]
    for c in case["components"]:
        cuts.append(float(c["start"]) - float(c["plastic_offset"]))
    b = sorted({x for x in cuts if 0.0 <= x <= length})
    rows = []
    for lo, hi in zip(b[:-1], b[1:], strict=True):
        mid = 0.5 * (lo + hi)
        mu0 = p0 = mu1 = p1 = 0.0
        for start, end, mass, load in segments:
            if start <= mid < end:
                mu0 += mass_scale * mass / (end - start)
                p0 += burst_scale * load
        j = np.searchsorted(nodes, mid) - 1
        if 0 <= j < nodes.size - 1:
            w = nodes[j + 1] - nodes[j]
            mu1, p1 = (mu_nodes[j + 1] - mu_nodes[j]) / w, (pc_nodes[j + 1] - pc_nodes[j]) / w
            mu0 += mu_nodes[j] + mu1 * (lo - nodes[j])
            p0 += pc_nodes[j] + p1 * (lo - nodes[j])
        rows.append([mu0, mu1, p0, p1, (hi - lo) * (mu0 + 0.5 * mu1 * (hi - lo))])
    rows = np.array(rows)
    rows[:, 4] = np.cumsum(rows[::-1, 4])[::-1]  # mass of [b_k, L]
    return b, [tuple(r) for r in rows]


def scipy_force(case, velocity, ts, rtol=1e-6):
    """Contact force [N] on the grid `ts` [s] of a half-sine DSM case at `velocity` [m/s].

    `atol` is `1e-3 rtol` times each state's scale (L for lengths, `v_i` for velocities),
    as in the sharp reference.
    """
    v_i, ts = float(velocity), np.asarray(ts, dtype=float)
    b, rows = _pieces(case)
    length, t_final = b[-1], float(ts[-1])
    comps = case["components"]
    if any(c.get("contact", "half-sine") != "half-sine" for c in comps):
        raise ValueError("the scipy baseline solves half-sine components only")
    f = math.sin(float(case["gamma"])) * math.cos(float(case["xi"]))
    threshold = [float(c["start"]) - float(c["plastic_offset"]) for c in comps]
    mass = [float(c["mass"]) for c in comps]
    amplitude = [math.sqrt(float(c["stiffness"]) * m) for c, m in zip(comps, mass, strict=True)]
    duration = [float(c["duration"]) for c in comps]
    hard = case["target"]["type"] == "deformable"
    constant = case["relative_velocity"] == "constant"
    aim_only = case["target_load"] == "aim_only"
    floor = float(case.get("mass_floor", 1e-6)) * (rows[0][4] + sum(mass))
    t0, V = [math.nan] * len(comps), [math.nan] * len(comps)

    def pulses(t):
        total = 0.0
        for i, start in enumerate(t0):
            if start <= t <= start + duration[i]:
                total += V[i] * amplitude[i] * math.sin(math.pi * (t - start) / duration[i])
        return total

    if hard:
        target = case["target"]
        m_t, k_t, c_t = (float(target[k]) for k in ("mass", "stiffness", "damping"))
        scale = np.array([length, v_i, length, v_i])
        state = np.array([0.0, v_i, 0.0, 0.0])
    else:
        scale = np.array([length, v_i])
        state = np.array([0.0, v_i])
    atol = 1e-3 * rtol * scale

    def make_rhs(k, riding):
        lo = b[k]
        mu0, mu1, p0, p1, m0 = rows[k]
        m0 += riding

        def rhs(t, y):
            x = y[0] - lo
            v = y[1] - f * y[3] if hard else y[1]
            pc = p0 + p1 * x
            dv = 0.0 if constant else -pc / max(m0 - x * (mu0 + 0.5 * mu1 * x), floor)
            if not hard:
                return (v, dv)
            aim = pc + (mu0 + mu1 * x) * v * v
            load = f * (aim if aim_only else aim + pulses(t))
            return (v, dv, y[3], (load - c_t * y[3] - k_t * y[2]) / m_t)

        return rhs

    def target_rhs(t, y):
        load = 0.0 if aim_only else f * pulses(t)
        return (0.0, 0.0, y[3], (load - c_t * y[3] - k_t * y[2]) / m_t)

    def stop(t, y):
        return y[1] - f * y[3] if hard else y[1]

    stop.terminal, stop.direction = True, -1
    pieces = []  # (start time, dense solution or None, piece index or -1 after the crush end)
    t, k, crushing = 0.0, 0, True
    while t < t_final:
        if crushing:
            for i, a in enumerate(threshold):
                if math.isnan(t0[i]) and a <= b[k]:
                    t0[i], V[i] = t, (v_i if constant else float(stop(t, state)))
        t_end = t_final
        if hard:
            t_end = min(
                [t_final, *(t0[i] + duration[i] for i in range(len(comps)) if t0[i] + duration[i] > t)]
            )
        if not crushing and not hard:
            pieces.append((t, None, -1))
            break
        if crushing:
            riding = sum(m for i, m in enumerate(mass) if math.isnan(t0[i]))
            reach = lambda tt, y, end=b[k + 1]: y[0] - end  # noqa: E731
            reach.terminal, reach.direction = True, 1
            sol = solve_ivp(
                make_rhs(k, riding),
                (t, t_end),
                state,
                rtol=rtol,
                atol=atol,
                events=(reach, stop),
                dense_output=True,
            )
        else:
            sol = solve_ivp(target_rhs, (t, t_end), state, rtol=rtol, atol=atol, dense_output=True)
        if sol.status < 0:
            raise RuntimeError(f"solve_ivp failed at t = {t:.6g} s: {sol.message}")
        pieces.append((t, sol.sol, k if crushing else -1))
        t, state = float(sol.t[-1]), sol.y[:, -1].copy()
        if crushing and sol.status == 1:
            if sol.t_events[1].size or k + 2 == len(b):
                crushing = False
            else:
                k += 1

    force = np.zeros_like(ts)
    starts = [p[0] for p in pieces]
    owner = np.searchsorted(starts, ts, side="right") - 1
    for n, (_, dense, k) in enumerate(pieces):
        sel = owner == n
        if k < 0 or not sel.any():
            continue
        y = dense(ts[sel])
        x, v = y[0] - b[k], (y[1] - f * y[3]) if hard else y[1]
        mu0, mu1, p0, p1, _ = rows[k]
        force[sel] = f * (p0 + p1 * x + (mu0 + mu1 * x) * v * v)
    for i, start in enumerate(t0):
        if not math.isnan(start):
            tau = ts - start
            on = (tau >= 0.0) & (tau <= duration[i])
            force += np.where(on, f * V[i] * amplitude[i] * np.sin(np.pi * tau / duration[i]), 0.0)
    return force
