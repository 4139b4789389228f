"""Sharp, event-based reference implementation of the drone strike model (DSM).

Independent implementation of sections 2.1-2.4 of ``shared/MODEL.md`` with
``scipy.integrate.solve_ivp`` and no smoothing at all. It serves as the ground
truth for tests of the smoothed implementation and as the benchmark baseline.

Every switch of the model is located with a terminal solve_ivp event and the
integration is restarted from the event state, so no discontinuity of the
right-hand side lies inside a step:

- contact of component i: the crush front reaches ``s = a_i - dplas_i``; the
  component leaves the rigid mass and its pulse starts (``t0_i``, ``V_i``);
- jumps of ``mu(s)`` or ``P_c(s)``: segment bounds and the end nodes of the
  table (interior table nodes are only kinks and need no restart);
- crush end: ``v = 0`` (rear part stopped) or ``s = L`` (rear part used up);
- hard impact only: the end ``t0_i + t_f,i`` of every pulse, which drives the
  target (in a soft impact the pulses are closed-form functions of time added
  to the force afterwards, only ``(s, v)`` is integrated).

Conventions where the specification leaves a choice:

- After the crush end the fragmenting terms vanish and ``s`` and ``v`` are
  frozen at their crush-end values (``v = 0`` if the rear part stopped). In a
  hard impact ``s`` and the rear velocity ``u`` are no longer integrated
  (``ds/dt = du/dt = 0``): the rear part is decoupled, while ``y, w`` keep
  integrating under the spring/damper and the pulses still running.
- Piecewise quantities are right-continuous: segments are ``[start, end)``, and
  a time of ``ts`` that coincides with an event belongs to the piece starting
  there (so the force at ``t_crush_end`` itself is already the post-crush one).
- The reported force is always the contact force ``f * P_axial`` (pulses
  included); ``target_load`` only selects what drives the target.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

__all__ = ["sharp_simulate", "closed_form_uniform", "crush_stop"]


class _Structure:
    """Fragmenting structure: mu(s) [kg/m], P_c(s) [N] and the uncrushed mass."""

    def __init__(self, case: dict):
        self.length = float(case["length"])
        mass_scale = float(case.get("mass_scale", 1.0))
        burst_scale = float(case.get("burst_scale", 1.0))

        seg = np.array([tuple(map(float, sg)) for sg in case["segments"]], dtype=float).reshape(-1, 4)
        start, end, mass, load = seg.T
        if np.any(end <= start):
            raise ValueError("every segment needs end > start")
        self.seg_start, self.seg_end = start, end
        self.seg_mu = mass_scale * mass / (end - start)
        self.seg_pc = burst_scale * load

        # No table is the same as an all-zero table over [0, L].
        table = case.get("table")
        if table is None:
            table = ([0.0, self.length], [0.0, 0.0], [0.0, 0.0])
        nodes, mu_nodes, pc_nodes = (np.asarray(a, dtype=float) for a in table)
        if nodes.ndim != 1 or nodes.size < 2 or np.any(np.diff(nodes) <= 0):
            raise ValueError("table s_nodes must be strictly increasing, at least two nodes")
        self.nodes = nodes
        self.mu_nodes = mass_scale * mu_nodes
        self.pc_nodes = burst_scale * pc_nodes
        # Cumulative integral of the piecewise-linear mu at the nodes (exact trapezoids).
        widths = np.diff(nodes)
        self.mu_slope = np.diff(self.mu_nodes) / widths
        self.mu_cum = np.concatenate(
            ([0.0], np.cumsum(0.5 * (self.mu_nodes[1:] + self.mu_nodes[:-1]) * widths))
        )

        # Crushed lengths where mu or P_c may jump.
        candidates = np.concatenate((start, end, nodes[[0, -1]]))
        self.jumps = np.unique(candidates[(candidates > 0.0) & (candidates < self.length)])

    def local(self, s):
        """mu(s) and P_c(s) for a scalar or an array of crushed lengths."""
        s = np.asarray(s, dtype=float)
        inside = (self.seg_start <= s[..., None]) & (s[..., None] < self.seg_end)
        mu = inside @ self.seg_mu + np.interp(s, self.nodes, self.mu_nodes, left=0.0, right=0.0)
        pc = inside @ self.seg_pc + np.interp(s, self.nodes, self.pc_nodes, left=0.0, right=0.0)
        return mu, pc

    def _table_cumulative(self, x):
        """Integral of the table's mu from nodes[0] to x (x clipped to the table)."""
        x = np.clip(x, self.nodes[0], self.nodes[-1])
        k = np.clip(np.searchsorted(self.nodes, x, side="right") - 1, 0, self.nodes.size - 2)
        dx = x - self.nodes[k]
        return self.mu_cum[k] + self.mu_nodes[k] * dx + 0.5 * self.mu_slope[k] * dx * dx

    def uncrushed_mass(self, s):
        """Fragmenting mass still uncrushed: integral of mu from s to L."""
        s = np.asarray(s, dtype=float)
        lo = np.maximum(s[..., None], self.seg_start)
        hi = np.minimum(self.seg_end, self.length)
        segments = np.clip(hi - lo, 0.0, None) @ self.seg_mu
        table = self._table_cumulative(self.length) - self._table_cumulative(np.minimum(s, self.length))
        return segments + np.maximum(table, 0.0)


def _terminal(fun, direction):
    """Mark an event function as terminal with the given crossing direction."""
    fun.terminal = True
    fun.direction = direction
    return fun


def sharp_simulate(
    case: dict, velocity: float, ts: np.ndarray, *, rtol=1e-10, atol=None, method="RK45"
) -> dict:
    """Integrate the sharp DSM (MODEL.md 2.1-2.4) and sample it on ``ts``.

    ``case`` is the plain-dict projectile/target description (SI units) used by
    the tests; ``velocity`` is the impact velocity ``v_i`` [m/s]; ``ts`` a
    non-decreasing time grid with ts[0] >= 0 and ts[-1] > 0 [s]. ``atol`` defaults to
    ``1e-3 * rtol`` times the scale of each state (L for lengths, v_i for
    velocities).

    Returns arrays over ``ts``: "force" (normal force f*P_axial) [N], "s", "v",
    "y", "w" (zeros for a rigid target); lists "t0", "V" per component (nan if
    never reached); "t_crush_end" (nan if after ts[-1]); "nfev" (total right-hand
    side evaluations over all pieces).
    """
    v_i = float(velocity)
    if not v_i > 0.0:
        raise ValueError("impact velocity must be positive")
    ts = np.asarray(ts, dtype=float)
    if ts.ndim != 1 or ts[0] < 0.0 or ts[-1] <= 0.0 or np.any(np.diff(ts) < 0.0):
        raise ValueError("ts must be a non-decreasing 1-D grid with ts[0] >= 0 and ts[-1] > 0")

    structure = _Structure(case)
    length = structure.length
    f = np.sin(float(case["gamma"])) * np.cos(float(case["xi"]))

    comps = case["components"]
    n_comp = len(comps)
    threshold = np.array([c["start"] - c["plastic_offset"] for c in comps], dtype=float)
    comp_mass = np.array([c["mass"] for c in comps], dtype=float)
    amplitude = np.sqrt(np.array([c["stiffness"] for c in comps], dtype=float) * comp_mass)
    duration = np.array([c["duration"] for c in comps], dtype=float)

    target = case["target"]
    if target["type"] not in ("rigid", "deformable"):
        raise ValueError(f"unknown target type {target['type']!r}")
    hard = target["type"] == "deformable"
    if case["relative_velocity"] not in ("variable", "constant"):
        raise ValueError(f"unknown relative_velocity {case['relative_velocity']!r}")
    constant = case["relative_velocity"] == "constant"
    if constant and hard:
        raise ValueError("relative_velocity='constant' is defined for a soft impact (rigid target) only")
    if case["target_load"] not in ("full", "aim_only"):
        raise ValueError(f"unknown target_load {case['target_load']!r}")
    aim_only = case["target_load"] == "aim_only"
    if hard:
        m_t, k_t, c_t = (float(target[key]) for key in ("mass", "stiffness", "damping"))

    total_mass = float(structure.uncrushed_mass(0.0)) + comp_mass.sum()
    mass_floor = float(case.get("mass_floor", 1e-6)) * total_mass

    # State: soft (s, v); hard (s, u, y, w) with u the absolute rear velocity.
    if hard:
        z = np.array([0.0, v_i, 0.0, 0.0])
        scale = np.array([length, v_i, length, v_i])
    else:
        z = np.array([0.0, v_i])
        scale = np.array([length, v_i])
    if atol is None:
        atol = 1e-3 * rtol * scale

    def relative_velocity(state):
        """v of the rear part against the target surface (works on (n_state, ...) arrays)."""
        return state[1] - f * state[3] if hard else state[1]

    def pulse_sum(t, t0, V):
        """Sum of the half-sine component pulses at time(s) t; unreached components (nan) give 0."""
        tau = np.asarray(t, dtype=float)[..., None] - t0
        on = (tau >= 0.0) & (tau <= duration)
        return np.where(on, V * amplitude * np.sin(np.pi * tau / duration), 0.0).sum(axis=-1)

    def make_rhs(crushing, riding_mass, t0, V):
        """Right-hand side for one piece; ``riding_mass`` is the mass of components not yet hit."""

        def rigid_mass(s):
            return max(float(structure.uncrushed_mass(s)) + riding_mass, mass_floor)

        if not hard:
            # Only used while crushing: after the crush end nothing is integrated.
            def rhs(t, state):
                s, v = state
                if constant:
                    return [v, 0.0]
                _, pc = structure.local(s)
                return [v, -pc / rigid_mass(s)]

            return rhs

        def rhs(t, state):
            s, u, y, w = state
            pulses = pulse_sum(t, t0, V)
            if crushing:
                v = u - f * w
                mu, pc = structure.local(s)
                aim = pc + mu * v * v
                ds, du = v, -pc / rigid_mass(s)
            else:
                aim, ds, du = 0.0, 0.0, 0.0
            load = f * (aim if aim_only else aim + pulses)
            return [ds, du, w, (load - c_t * w - k_t * y) / m_t]

        return rhs

    # Event bookkeeping.
    t0 = np.full(n_comp, np.nan)
    V = np.full(n_comp, np.nan)
    hit = threshold <= 0.0
    t0[hit] = 0.0
    V[hit] = v_i
    passed = np.zeros(structure.jumps.size, dtype=bool)
    ended = np.zeros(n_comp, dtype=bool)  # pulse over (hard impact bookkeeping)
    crushing = True
    t_crush_end = s_end = v_end = np.nan

    t, t_final = 0.0, float(ts[-1])
    tol_s, tol_v, tol_t = 1e-12 * length, 1e-12 * v_i, 1e-12 * max(t_final, 1e-300)
    pieces = []  # (start time, callable time array -> state array, crushing)
    nfev = 0

    while t < t_final:
        if not crushing and not hard:
            # Soft impact after the crush end: nothing left to integrate.
            frozen = z.copy()
            pieces.append((t, lambda tt, zz=frozen: np.repeat(zz[:, None], np.size(tt), axis=1), False))
            break

        events, tags = [], []
        if crushing:
            for i in np.flatnonzero(~hit):
                events.append(_terminal(lambda tt, zz, a=threshold[i]: zz[0] - a, 1))
                tags.append(("contact", i))
            for j in np.flatnonzero(~passed):
                events.append(_terminal(lambda tt, zz, b=structure.jumps[j]: zz[0] - b, 1))
                tags.append(("jump", j))
            events.append(_terminal(lambda tt, zz: relative_velocity(zz), -1))
            tags.append(("stop", None))
            events.append(_terminal(lambda tt, zz: zz[0] - length, 1))
            tags.append(("used_up", None))
        if hard:
            for i in np.flatnonzero(hit & ~ended):
                events.append(_terminal(lambda tt, zz, te=t0[i] + duration[i]: tt - te, 1))
                tags.append(("pulse_end", i))

        rhs = make_rhs(crushing, comp_mass[~hit].sum(), t0.copy(), V.copy())
        sol = solve_ivp(
            rhs,
            (t, t_final),
            z,
            method=method,
            rtol=rtol,
            atol=atol,
            events=events or None,
            dense_output=True,
        )
        if sol.status < 0:
            raise RuntimeError(f"solve_ivp failed at t = {t:.6g} s: {sol.message}")
        nfev += sol.nfev
        pieces.append((t, sol.sol, crushing))
        t, z = float(sol.t[-1]), sol.y[:, -1].copy()
        if sol.status == 0:
            break

        # The event that stopped the piece, plus any other event within round-off of it.
        fired = {tags[k] for k, te in enumerate(sol.t_events) if te.size}
        s_e, v_e = z[0], relative_velocity(z)
        if crushing:
            reached = ~hit & (threshold <= s_e + tol_s)
            reached[[i for kind, i in fired if kind == "contact"]] = True
            t0[reached] = t
            V[reached] = v_i if constant else v_e
            hit |= reached
            passed |= structure.jumps <= s_e + tol_s
            stopped = ("stop", None) in fired or v_e <= tol_v
            if stopped or ("used_up", None) in fired or s_e >= length - tol_s:
                crushing = False
                t_crush_end, s_end = t, s_e
                v_end = 0.0 if stopped else v_e
        if hard:
            ended |= hit & (t0 + duration <= t + tol_t)

    # Sample the pieces on ts (right-continuous: a time at an event belongs to the next piece).
    starts = np.array([p[0] for p in pieces])
    piece_of = np.clip(np.searchsorted(starts, ts, side="right") - 1, 0, len(pieces) - 1)
    s_out, v_out = np.empty_like(ts), np.empty_like(ts)
    y_out, w_out = np.zeros_like(ts), np.zeros_like(ts)
    aim_out = np.zeros_like(ts)
    for k, (_, state_at, crush) in enumerate(pieces):
        sel = piece_of == k
        if not sel.any():
            continue
        states = state_at(ts[sel])
        if crush:
            s_out[sel], v_out[sel] = states[0], relative_velocity(states)
            mu, pc = structure.local(states[0])
            aim_out[sel] = pc + mu * v_out[sel] ** 2
        else:
            s_out[sel], v_out[sel] = s_end, v_end
        if hard:
            y_out[sel], w_out[sel] = states[2], states[3]

    force = f * (aim_out + pulse_sum(ts, t0, V))
    return {
        "force": force,
        "s": s_out,
        "v": v_out,
        "y": y_out,
        "w": w_out,
        "t0": [float(x) for x in t0],
        "V": [float(x) for x in V],
        "t_crush_end": t_crush_end,
        "nfev": nfev,
    }


def closed_form_uniform(mu, P_c, L, v_i, s):
    """v(s) for uniform mu, constant P_c, no components, rigid target (MODEL.md 8).

    v^2 = v_i^2 - (2 P_c / mu) ln(L / (L - s)); 0 beyond the stop point s*.
    """
    s = np.asarray(s, dtype=float)
    with np.errstate(divide="ignore"):
        v2 = v_i**2 - (2.0 * P_c / mu) * np.log(L / (L - s))
    return np.sqrt(np.clip(v2, 0.0, None))


def crush_stop(mu, P_c, L, v_i):
    """Crushed length where the rear part stops (MODEL.md 8).

    s* = L (1 - exp(-mu v_i^2 / (2 P_c))); L if P_c = 0.
    """
    if P_c == 0:
        return float(L)
    return L * (1.0 - np.exp(-mu * v_i**2 / (2.0 * P_c)))
