"""Sharp, event-based reference implementation of the drone strike model (DSM).

Independent implementation of sections 2.1-2.4 and 9 of ``shared/MODEL.md`` with
``scipy.integrate.solve_ivp`` and no smoothing at all. It serves as the ground
truth for tests of the smoothed implementation and as the benchmark baseline.

Every switch of the model is located with a terminal solve_ivp event and the
integration is restarted from the event state, so no discontinuity or kink of the
right-hand side lies inside a step:

- contact of component i: the crush front reaches ``s = a_i - dplas_i``; the
  component leaves the rigid mass and its pulse starts (``t0_i``, ``V_i``);
- jumps of ``mu(s)`` or ``P_c(s)``: segment bounds and the end nodes of the
  table (interior table nodes are only kinks and need no restart);
- crush end: ``v = 0`` (rear part stopped) or ``s = L`` (rear part used up);
- hard impact only: the end ``t0_i + t_f,i`` of every half-sine pulse, which drives
  the target (in a soft impact the pulses are closed-form functions of time added
  to the force afterwards, only ``(s, v)`` is integrated);
- elastic-plastic components (MODEL.md 9): yield onset (overlap reaches ``p_y`` on
  the virgin elastic line), peak (overlap rate 0: unloading starts), separation
  (force 0 while unloading), re-loading onto the envelope (overlap back at
  ``p_max``), re-contact of a separated body, and for geometric stacking the
  contact of ``j`` with the rear face of ``i`` (gap 0).

Elastic-plastic components are free bodies after their contact, each with the
state (overlap ``o``, relative velocity ``r`` against the target surface). A wall
body's overlap is ``p_i`` (with the target face), a stacked body's is ``q_j`` (with the
rear face of the body it lands on). The state of the piece-wise solve grows by two
entries at each such contact. A soft impact with only half-sine components keeps
the fast path (only ``(s, v)``).

Conventions where the specification leaves a choice:

- After the crush end the fragmenting terms vanish and ``s`` and ``v`` are
  frozen at their crush-end values (``v = 0`` if the rear part stopped). In a
  hard impact ``s`` and the rear velocity ``u`` are no longer integrated
  (``ds/dt = du/dt = 0``): the rear part is decoupled, while ``y, w`` keep
  integrating under the spring/damper and the pulses and bodies still running.
- Piecewise quantities are right-continuous: segments are ``[start, end)``, and
  a time of ``ts`` that coincides with an event belongs to the piece starting
  there (so the force at ``t_crush_end`` itself is already the post-crush one).
- The reported force is always the contact force ``f * P_axial`` (pulses and wall
  forces of elastic-plastic bodies included); ``target_load`` only selects what
  drives the target.
- Elastic-plastic bodies are integrated up to ``ts[-1]``; a separated body may
  touch again (re-contact where the unloading line of its history gives a
  positive force, ``o > p_max - F_env(p_max)/k_u``), e.g. when pushed back by a
  stacked body.
- Geometric stacking: a stacked component ``j`` meets the body ``i`` it stacks on
  only after ``i``'s own contact (it rides with the rear part before; if ``i`` is
  never reached, neither is ``j``). If at ``t0_i`` the gap
  ``a_j - s - l_i`` is already <= 0 (windows overlapping), ``j`` touches ``i`` at
  ``t0_i`` with ``q = 0``. ``a_j < a_i`` is rejected. After the crush end the stopped
  rear part keeps ``j`` at ``a_j - s_end`` with velocity ``v_end`` (0 if it
  stopped): a rebounding ``i`` can still meet it there. ``plastic_offset`` of a
  stacked component is ignored; chains (``k`` on ``j`` on ``i``) work the same way.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

__all__ = [
    "sharp_simulate",
    "closed_form_uniform",
    "crush_stop",
    "elastic_plastic_pulse",
    "elastic_plastic_peak",
    "elastic_plastic_restitution",
    "elastic_plastic_flattening",
    "elastic_plastic_duration",
    "half_sine_equivalent",
]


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


class _Law:
    """Elastic-plastic contact law (MODEL.md 9.1) on an overlap p [m]; forces [N].

    Envelope ``k_el p`` up to ``p_y = F_y/k_el``, then ``F_y + k_p p_y^(1-n) (p - p_y)^n``;
    unloading/re-loading with ``k_u`` along the line through ``(p_max, F_env(p_max))``.
    Phases: "E" elastic envelope, "P" plastic envelope, "U" on the unloading line, "F" free.
    """

    def __init__(self, k_el, F_y, k_p, k_u, n):
        self.k_el, self.F_y, self.k_p, self.k_u, self.n = (float(x) for x in (k_el, F_y, k_p, k_u, n))
        if not (self.k_el > 0 and self.F_y > 0 and self.k_p >= 0 and self.k_u > 0 and self.n > 0):
            raise ValueError(
                "elastic-plastic law needs stiffness > 0, yield_force > 0, hardening >= 0, "
                "unloading_stiffness > 0, hardening_exponent > 0"
            )
        self.p_y = self.F_y / self.k_el
        self.k_p_n = self.k_p * self.p_y ** (1.0 - self.n) if math.isfinite(self.p_y) else 0.0

    def plastic(self, p):
        """Plastic branch of the envelope [N] (p >= p_y)."""
        if self.n == 1.0:
            return self.F_y + self.k_p * (p - self.p_y)
        return self.F_y + self.k_p_n * np.maximum(p - self.p_y, 0.0) ** self.n

    def envelope(self, p):
        """Loading envelope F_env(p) [N]."""
        p = np.asarray(p, dtype=float)
        with np.errstate(invalid="ignore"):
            return np.where(p <= self.p_y, self.k_el * p, self.plastic(p))

    def force(self, phase, p, p_max):
        """Force [N] in a given phase, without the clip at 0 (smooth inside a piece)."""
        if phase == "E":
            return self.k_el * p
        if phase == "P":
            return self.plastic(p)
        if phase == "U":
            return float(self.envelope(p_max)) - self.k_u * (p_max - p)
        return 0.0 * p

    def separation(self, p_max):
        """Overlap [m] where the unloading line from p_max reaches F = 0 (the flattening)."""
        return p_max - float(self.envelope(p_max)) / self.k_u


class _Body:
    """An elastic-plastic component; a free body after its contact (MODEL.md 9)."""

    def __init__(self, index, law, mass, lower, length, start, o_scale):
        self.index, self.law, self.mass = index, law, mass
        self.lower = lower  # the _Body it stacks on, None for the target
        self.length, self.start, self.o_scale = length, start, o_scale
        self.active = False
        self.slot = -1  # state index of the overlap; the velocity follows
        self.phase, self.p_max = "E", 0.0
        self.r_lower0 = 0.0  # velocity of the lower body at contact (0 for the target)


def _terminal(fun, direction):
    """Mark an event function as terminal with the given crossing direction."""
    fun.terminal = True
    fun.direction = direction
    return fun


def _component_law(comp: dict, stacked: bool, stack_hardening: float) -> _Law:
    """The law of an elastic-plastic component dict; for a stacked one, in series with itself."""
    k_el = float(comp["stiffness"])
    F_y = float(comp["yield_force"])
    k_p = float(comp["hardening"])
    k_u = float(comp.get("unloading_stiffness", k_el))
    n = float(comp.get("hardening_exponent", 1.0))
    if stacked:
        return _Law(k_el / 2.0, F_y, stack_hardening * k_p / 2.0, k_u / 2.0, n)
    return _Law(k_el, F_y, k_p, k_u, n)


def sharp_simulate(
    case: dict, velocity: float, ts: np.ndarray, *, rtol=1e-10, atol=None, method="RK45"
) -> dict:
    """Integrate the sharp DSM (MODEL.md 2.1-2.4, 9) and sample it on ``ts``.

    ``case`` is the plain-dict projectile/target description (SI units) used by
    the tests; ``velocity`` is the impact velocity ``v_i`` [m/s]; ``ts`` a
    non-decreasing time grid with ts[0] >= 0 and ts[-1] > 0 [s]. ``atol`` defaults to
    ``1e-3 * rtol`` times the scale of each state (L for lengths, v_i for
    velocities, ``v_i sqrt(m/k_el)`` for overlaps of elastic-plastic bodies).

    Per component, optional keys: ``contact`` ("half-sine" default: ``stiffness`` = k_e
    [N/m], ``duration`` = t_f [s]; or "elastic-plastic": ``stiffness`` = k_el,
    ``yield_force`` = F_y [N], ``hardening`` = k_p [N/m], ``unloading_stiffness`` = k_u
    (default k_el), ``hardening_exponent`` = n (default 1)), ``length`` = b - a [m],
    ``stacks_on`` (index or None). Case keys ``stacking`` ("offset" default, or
    "geometric": MODEL.md 9.2) and ``stack_hardening`` (default 1).

    Returns arrays over ``ts``: "force" (normal force f*P_axial) [N], "s", "v",
    "y", "w" (zeros for a rigid target), "component_force" (n_comp, len(ts)) [N]
    (half-sine pulse; wall force of a wall body; force of a stacked body on the one
    below), "component_overlap" [m] and "component_velocity" [m/s] (n_comp, len(ts);
    elastic-plastic bodies after contact, velocity relative to the target surface; nan
    otherwise); lists per component "t0", "V" (nan if never reached), "peak_force"
    [N], "restitution" (minus the overlap rate at ts[-1] over the one at contact, for a
    body separated at ts[-1], else nan: the rebound of a body that later met nothing
    more; a half-sine gives its implied ``2 t_f sqrt(k_e/m)/pi - 1`` once ended),
    "flattening" [m] (``p_max - F_env(p_max)/k_u``; nan for half-sine); "t_crush_end"
    (nan if after ts[-1]); "nfev" (total right-hand side evaluations over all pieces).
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
    kinds = [c.get("contact", "half-sine") for c in comps]
    for kind in kinds:
        if kind not in ("half-sine", "elastic-plastic"):
            raise ValueError(f"unknown contact {kind!r}")
    ep = np.array([kind == "elastic-plastic" for kind in kinds], dtype=bool)
    hs = ~ep
    stacking = case.get("stacking", "offset")
    if stacking not in ("offset", "geometric"):
        raise ValueError(f"unknown stacking {stacking!r}")
    stack_hardening = float(case.get("stack_hardening", 1.0))

    # Geometric stacking: which component each one lands on (None: the target).
    lower_of = [None] * n_comp
    if stacking == "geometric":
        for j, c in enumerate(comps):
            below = c.get("stacks_on")
            if below is None:
                continue
            below = int(below)
            if not 0 <= below < n_comp or below == j:
                raise ValueError(f"component {j}: stacks_on {below} is not another component")
            if not (ep[j] and ep[below]):
                raise ValueError(f"component {j}: geometric stacking needs both components elastic-plastic")
            if "length" not in comps[below]:
                raise ValueError(f"component {below}: geometric stacking needs its 'length'")
            if comps[j]["start"] < comps[below]["start"]:
                raise ValueError(f"component {j} stacks on component {below}, which lies behind it")
            lower_of[j] = below
        for j in range(n_comp):  # no cycles
            seen, k = set(), j
            while lower_of[k] is not None:
                if k in seen:
                    raise ValueError("stacks_on forms a cycle")
                seen.add(k)
                k = lower_of[k]
    stacked = np.array([b is not None for b in lower_of], dtype=bool)

    threshold = np.array(
        [c["start"] if stacked[i] else c["start"] - c["plastic_offset"] for i, c in enumerate(comps)],
        dtype=float,
    )
    comp_mass = np.array([c["mass"] for c in comps], dtype=float)
    amplitude = np.array(
        [math.sqrt(float(c["stiffness"]) * float(c["mass"])) if hs[i] else 0.0 for i, c in enumerate(comps)],
        dtype=float,
    )
    duration = np.array([float(c["duration"]) if hs[i] else 1.0 for i, c in enumerate(comps)], dtype=float)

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

    # Elastic-plastic bodies (lower bodies are built first: stacks_on may point anywhere).
    bodies: dict[int, _Body] = {}

    def build(i):
        if i not in bodies:
            c = comps[i]
            law = _component_law(c, bool(stacked[i]), stack_hardening)
            lower = build(lower_of[i]) if stacked[i] else None
            o_scale = v_i * math.sqrt(comp_mass[i] / law.k_el)
            bodies[i] = _Body(
                i,
                law,
                float(comp_mass[i]),
                lower,
                float(c.get("length", math.nan)),
                float(c["start"]),
                o_scale,
            )
        return bodies[i]

    for i in np.flatnonzero(ep):
        build(int(i))
    active: list[_Body] = []  # in order of activation (= order in the state vector)

    # State: soft (s, v); hard (s, u, y, w) with u the absolute rear velocity; then (o, r) per body.
    if hard:
        z = np.array([0.0, v_i, 0.0, 0.0])
        scale = np.array([length, v_i, length, v_i])
    else:
        z = np.array([0.0, v_i])
        scale = np.array([length, v_i])
    n_base = z.size
    if atol is None:
        atol = 1e-3 * rtol * scale
        atol_body = None
    else:
        atol_body = float(atol) if np.ndim(atol) == 0 else None
    atol = np.broadcast_to(np.asarray(atol, dtype=float), (n_base,)).copy() if np.ndim(atol) else atol

    def relative_velocity(state):
        """v of the rear part against the target surface (works on (n_state, ...) arrays)."""
        return state[1] - f * state[3] if hard else state[1]

    def pulse_sum(t, t0, V):
        """Sum of the half-sine component pulses at time(s) t; unreached components (nan) give 0."""
        tau = np.asarray(t, dtype=float)[..., None] - t0
        on = (tau >= 0.0) & (tau <= duration)
        return np.where(on, V * amplitude * np.sin(np.pi * tau / duration), 0.0).sum(axis=-1)

    def make_rhs(crushing, riding_mass, t0, V, snap):
        """Right-hand side for one piece; ``riding_mass`` is the mass of components not yet hit;
        ``snap`` the active bodies as (slot, lower position in snap or -1, law, phase, p_max, mass)."""

        def rigid_mass(s):
            return max(float(structure.uncrushed_mass(s)) + riding_mass, mass_floor)

        def body_forces(state):
            forces = [law.force(ph, state[sl], pm) for sl, _, law, ph, pm, _ in snap]
            wall = sum(F for F, entry in zip(forces, snap, strict=True) if entry[1] < 0)
            return forces, wall

        def body_derivs(state, forces, frame):
            net = [-F for F in forces]
            for F, entry in zip(forces, snap, strict=True):
                if entry[1] >= 0:
                    net[entry[1]] += F
            out = []
            for k, (sl, lo, _, _, _, mass) in enumerate(snap):
                rate = state[sl + 1] - (state[snap[lo][0] + 1] if lo >= 0 else 0.0)
                out += [rate, net[k] / mass - frame]
            return out

        if not hard:

            def rhs(t, state):
                if crushing:
                    v = state[1]
                    if constant:
                        base = [v, 0.0]
                    else:
                        _, pc = structure.local(state[0])
                        base = [v, -pc / rigid_mass(state[0])]
                else:
                    base = [0.0, 0.0]
                if not snap:
                    return base
                forces, _ = body_forces(state)
                return base + body_derivs(state, forces, 0.0)

            return rhs

        def rhs(t, state):
            s, u, y, w = state[:4]
            pulses = pulse_sum(t, t0, V)
            if crushing:
                v = u - f * w
                mu, pc = structure.local(s)
                aim = pc + mu * v * v
                ds, du = v, -pc / rigid_mass(s)
            else:
                aim, ds, du = 0.0, 0.0, 0.0
            if snap:
                forces, wall = body_forces(state)
                contact = aim + pulses + wall
            else:
                contact = aim + pulses
            load = f * (aim if aim_only else contact)
            wdot = (load - c_t * w - k_t * y) / m_t
            if not snap:
                return [ds, du, w, wdot]
            return [ds, du, w, wdot] + body_derivs(state, forces, f * wdot)

        return rhs

    # Event bookkeeping.
    t0 = np.full(n_comp, np.nan)
    V = np.full(n_comp, np.nan)
    hit = (threshold <= 0.0) & ~stacked
    t0[hit] = 0.0
    V[hit] = v_i
    passed = np.zeros(structure.jumps.size, dtype=bool)
    ended = np.zeros(n_comp, dtype=bool)  # pulse over (hard impact bookkeeping)
    crushing = True
    t_crush_end = s_end = v_end = np.nan

    t, t_final = 0.0, float(ts[-1])
    tol_s, tol_v, tol_t = 1e-12 * length, 1e-12 * v_i, 1e-12 * max(t_final, 1e-300)
    pieces = []  # (start time, callable time array -> state array, crushing, body snapshot)
    nfev = 0

    # --- elastic-plastic bodies: state access, activation, phase changes ---
    def rate_of(b, state):
        """Overlap rate of body b: its velocity minus that of the body below (0 for the target)."""
        return state[b.slot + 1] - (state[b.lower.slot + 1] if b.lower is not None else 0.0)

    def rear_face(b, state):
        """Distance of b's rear face from the target face [m]."""
        front = (rear_face(b.lower, state) if b.lower is not None else 0.0) - state[b.slot]
        return front + b.length

    def gap_of(b, state):
        """Gap between a riding stacked body's front (a_j - s) and the rear face of the body below."""
        return (b.start - state[0]) - rear_face(b.lower, state)

    def activate(b, velocity_now):
        nonlocal z, atol
        b.active, b.slot, b.phase, b.p_max = True, z.size, "E", 0.0
        b.r_lower0 = z[b.lower.slot + 1] if b.lower is not None else 0.0
        z = np.append(z, [0.0, velocity_now])
        if np.ndim(atol):
            body_tol = [1e-3 * rtol * b.o_scale, 1e-3 * rtol * v_i] if atol_body is None else [atol_body] * 2
            atol = np.append(atol, body_tol)
        active.append(b)
        t0[b.index], V[b.index] = t, velocity_now
        hit[b.index] = True

    def transition(b, kind):
        o = float(z[b.slot])
        if kind == "yield":
            b.phase = "P"
        elif kind == "peak":
            b.p_max, b.phase = max(b.p_max, o), "U"
        elif kind == "reload":
            b.phase = "P" if b.p_max >= b.law.p_y else "E"
        elif kind == "separate":
            b.phase = "F"
        elif kind == "recontact":
            b.phase = "U"

    def due(b, fresh):
        """The phase change of b that is due at the current state, or None.

        solve_ivp locates an event only to ~1e-15 s, so at a stop another body's event function
        (a tie, e.g. two identical motors) can sit just past its crossing: "clearly past" the
        crossing (beyond the tolerance) is always due; "at" the crossing (within the tolerance,
        moving through it) only for a body that did not just change phase (``fresh``), whose new
        event functions start at 0 up to that round-off.
        """
        o, rate, law = float(z[b.slot]), float(rate_of(b, z)), b.law
        tol_o, tol_r = 1e-9 * b.o_scale, 1e-9 * v_i
        near = not fresh
        if b.phase == "E" and (o > law.p_y + tol_o or (near and o >= law.p_y - tol_o and rate > 0.0)):
            return "yield"
        if b.phase in "EP" and (rate < -tol_r or (near and rate <= tol_r)) and o > tol_o:
            return "peak"
        if b.phase == "U":
            if o > b.p_max + tol_o or (near and o >= b.p_max - tol_o and rate > tol_r):
                return "reload"
            F, tol_F = law.force("U", o, b.p_max), law.k_u * tol_o
            if F < -tol_F or (near and F <= tol_F and rate < 0.0):
                return "separate"
        if b.phase == "F":
            p_sep = law.separation(b.p_max)
            if o > p_sep + tol_o or (near and o >= p_sep - tol_o and rate > tol_r):
                return "recontact"
        return None

    def settle(velocity_now, fresh):
        """Phase changes and stacked contacts due at the current state; ``fresh``: indices of the
        bodies that changed phase (or touched) at this time already."""
        for _ in range(4 * len(bodies) + 4):
            changed = False
            for b in list(active):
                kind = due(b, b.index in fresh)
                if kind is not None:
                    transition(b, kind)
                    fresh.add(b.index)
                    changed = True
            for b in bodies.values():
                if not b.active and b.lower is not None and b.lower.active and gap_of(b, z) <= tol_s:
                    activate(b, velocity_now)
                    fresh.add(b.index)
                    changed = True
            if not changed:
                return
        raise RuntimeError(f"elastic-plastic phase changes do not settle at t = {t:.6g} s")

    for i in np.flatnonzero(hit & ep):
        activate(bodies[int(i)], v_i)
    settle(v_i, {int(i) for i in np.flatnonzero(hit & ep)})

    while t < t_final:
        if not crushing and not hard and not active:
            # Soft impact after the crush end: nothing left to integrate.
            frozen = z.copy()
            pieces.append((t, lambda tt, zz=frozen: np.repeat(zz[:, None], np.size(tt), axis=1), False, ()))
            break
        if len(pieces) > 100000:
            raise RuntimeError("too many pieces: events do not make progress")

        events, tags = [], []
        if crushing:
            for i in np.flatnonzero(~hit & ~stacked):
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
            for i in np.flatnonzero(hit & hs & ~ended):
                events.append(_terminal(lambda tt, zz, te=t0[i] + duration[i]: tt - te, 1))
                tags.append(("pulse_end", i))
        for b in bodies.values():
            if not b.active and b.lower is not None and b.lower.active:
                events.append(_terminal(lambda tt, zz, b=b: gap_of(b, zz), -1))
                tags.append(("gap", b.index))
        for b in active:
            law, sl, lsl = b.law, b.slot, (b.lower.slot if b.lower is not None else -1)

            def rate(tt, zz, sl=sl, lsl=lsl):
                return zz[sl + 1] - (zz[lsl + 1] if lsl >= 0 else 0.0)

            if b.phase == "E" and math.isfinite(law.p_y):
                events.append(_terminal(lambda tt, zz, sl=sl, py=law.p_y: zz[sl] - py, 1))
                tags.append(("yield", b.index))
            if b.phase in "EP":
                events.append(_terminal(rate, -1))
                tags.append(("peak", b.index))
            elif b.phase == "U":
                f_max = float(law.envelope(b.p_max))
                events.append(_terminal(lambda tt, zz, sl=sl, pm=b.p_max: zz[sl] - pm, 1))
                tags.append(("reload", b.index))
                events.append(
                    _terminal(
                        lambda tt, zz, sl=sl, pm=b.p_max, fm=f_max, ku=law.k_u: fm - ku * (pm - zz[sl]), -1
                    )
                )
                tags.append(("separate", b.index))
            elif b.phase == "F":
                p_sep = law.separation(b.p_max)
                events.append(_terminal(lambda tt, zz, sl=sl, ps=p_sep: zz[sl] - ps, 1))
                tags.append(("recontact", b.index))

        pos = {b.index: k for k, b in enumerate(active)}
        snap = tuple(
            (b.slot, pos[b.lower.index] if b.lower is not None else -1, b.law, b.phase, b.p_max, b.mass)
            for b in active
        )
        rhs = make_rhs(crushing, comp_mass[~hit].sum(), t0.copy(), V.copy(), snap)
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
        pieces.append((t, sol.sol, crushing, tuple((b.index, b.slot, b.phase, b.p_max) for b in active)))
        t, z = float(sol.t[-1]), sol.y[:, -1].copy()
        if sol.status == 0:
            break

        # The event that stopped the piece, plus any other event within round-off of it.
        fired = {tags[k] for k, te in enumerate(sol.t_events) if te.size}
        fresh = set()  # bodies that change phase or touch now
        s_e, v_e = z[0], relative_velocity(z)
        if crushing:
            reached = ~hit & ~stacked & (threshold <= s_e + tol_s)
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
            for i in np.flatnonzero(reached & ep):
                activate(bodies[int(i)], V[i])
                fresh.add(int(i))
        if hard:
            ended |= hit & hs & (t0 + duration <= t + tol_t)
        velocity_now = v_i if constant else (v_e if crushing else v_end)
        for kind, i in fired:
            if kind in ("yield", "peak", "reload", "separate", "recontact"):
                transition(bodies[i], kind)
                fresh.add(i)
            elif kind == "gap":
                activate(bodies[i], velocity_now)
                fresh.add(i)
        settle(velocity_now, fresh)

    # Sample the pieces on ts (right-continuous: a time at an event belongs to the next piece).
    starts = np.array([p[0] for p in pieces])
    piece_of = np.clip(np.searchsorted(starts, ts, side="right") - 1, 0, len(pieces) - 1)
    s_out, v_out = np.empty_like(ts), np.empty_like(ts)
    y_out, w_out = np.zeros_like(ts), np.zeros_like(ts)
    aim_out = np.zeros_like(ts)
    comp_force = np.zeros((n_comp, ts.size))
    comp_overlap = np.full((n_comp, ts.size), np.nan)
    comp_velocity = np.full((n_comp, ts.size), np.nan)
    for k, (_, state_at, crush, body_snap) in enumerate(pieces):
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
        for i, slot, phase, p_max in body_snap:
            o = states[slot]
            comp_overlap[i, sel], comp_velocity[i, sel] = o, states[slot + 1]
            comp_force[i, sel] = np.maximum(bodies[i].law.force(phase, o, p_max), 0.0)

    t0_hs = np.where(hs, t0, np.nan)
    pulses = pulse_sum(ts, t0_hs, V)
    comp_force[hs] = np.where(
        ((ts - t0[hs, None]) >= 0) & ((ts - t0[hs, None]) <= duration[hs, None]),
        (V * amplitude)[hs, None] * np.sin(np.pi * (ts - t0[hs, None]) / duration[hs, None]),
        0.0,
    )
    wall = comp_force[ep & ~stacked].sum(axis=0) if np.any(ep) else 0.0
    force = f * (aim_out + pulses + wall) if np.any(ep) else f * (aim_out + pulses)

    peak, restitution, flattening = np.full(n_comp, np.nan), np.full(n_comp, np.nan), np.full(n_comp, np.nan)
    for i in np.flatnonzero(hs & hit):
        peak[i] = V[i] * amplitude[i]
        if t0[i] + duration[i] <= t_final:
            restitution[i] = (
                2.0 * duration[i] * math.sqrt(comps[i]["stiffness"] / comp_mass[i]) / math.pi - 1.0
            )
    for b in active:
        p_max = max(b.p_max, float(z[b.slot])) if b.phase in "EP" else b.p_max
        peak[b.index] = float(b.law.envelope(p_max))
        flattening[b.index] = b.law.separation(p_max)
        approach = V[b.index] - b.r_lower0
        if b.phase == "F" and approach > 0.0:
            restitution[b.index] = -float(rate_of(b, z)) / approach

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
        "component_force": comp_force,
        "component_overlap": comp_overlap,
        "component_velocity": comp_velocity,
        "peak_force": [float(x) for x in peak],
        "restitution": [float(x) for x in restitution],
        "flattening": [float(x) for x in flattening],
    }


# --- closed forms of MODEL.md 9.1 (one component, rigid target, n = 1) -----------------------


def _pulse_phases(V, m, k_el, F_y, k_p, k_u):
    """Times [s] and amplitudes [N] of the closed-form pulse: (tau_1, tau_2, t_end, F_m, phi, p_max)."""
    V, m, k_el, F_y, k_p, k_u = (float(x) for x in (V, m, k_el, F_y, k_p, k_u))
    amp = V * math.sqrt(k_el * m)
    w_el, w_u = math.sqrt(k_el / m), math.sqrt(k_u / m)
    if F_y >= amp:  # never yields: elastic quarter period up, k_u quarter period down
        tau_1 = tau_2 = 0.5 * math.pi / w_el
        F_m, phi, p_max = amp, 0.5 * math.pi, V / w_el
    else:
        tau_1 = math.asin(F_y / amp) / w_el
        V1_sq = (amp - F_y) * (amp + F_y) / (k_el * m)
        F_m = math.sqrt(F_y**2 + k_p * m * V1_sq)
        p_max = F_y / k_el + m * V1_sq / (F_m + F_y)  # p_y + (F_m - F_y)/k_p, fine at k_p = 0
        if k_p > 0.0:
            rise = math.sqrt(k_p * m * V1_sq)  # F_m cos(phi)
            phi = math.atan2(F_y, rise)
            tau_2 = tau_1 + math.atan2(rise, F_y) / math.sqrt(k_p / m)
        else:
            phi = 0.5 * math.pi
            tau_2 = tau_1 + m * math.sqrt(V1_sq) / F_y
    return tau_1, tau_2, tau_2 + 0.5 * math.pi / w_u, F_m, phi, p_max


def elastic_plastic_pulse(tau, V, m, k_el, F_y, k_p, k_u=None):
    """Closed-form force [N] of one component on a rigid target (MODEL.md 9.1, n = 1).

    ``tau`` = t - t0 [s] (scalar or array), ``V`` contact velocity [m/s], ``m`` mass [kg],
    ``k_el`` elastic stiffness [N/m], ``F_y`` yield force [N], ``k_p`` hardening [N/m]
    (0: constant force F_y while plastic), ``k_u`` unloading stiffness [N/m] (default k_el).
    Elastic rise ``V sqrt(k_el m) sin(w_el tau)`` up to F_y, plastic rise
    ``F_m sin(w_p (tau - tau_1) + phi)`` up to ``F_m``, elastic drop ``F_m cos(w_u tau')``
    for a quarter period; 0 outside. If F_y >= V sqrt(k_el m) it never yields.
    """
    k_u = k_el if k_u is None else k_u
    tau_1, tau_2, t_end, F_m, phi, _ = _pulse_phases(V, m, k_el, F_y, k_p, k_u)
    tau = np.asarray(tau, dtype=float)
    amp = V * math.sqrt(k_el * m)
    out = np.zeros_like(tau)
    rise_el = (tau >= 0.0) & (tau < tau_1)
    out[rise_el] = amp * np.sin(math.sqrt(k_el / m) * tau[rise_el])
    rise_pl = (tau >= tau_1) & (tau < tau_2)
    if k_p > 0.0:
        out[rise_pl] = F_m * np.sin(math.sqrt(k_p / m) * (tau[rise_pl] - tau_1) + phi)
    else:
        out[rise_pl] = F_y
    drop = (tau >= tau_2) & (tau <= t_end)
    out[drop] = F_m * np.cos(math.sqrt(k_u / m) * (tau[drop] - tau_2))
    return out if out.ndim else float(out)


def elastic_plastic_peak(V, m, k_el, F_y, k_p, k_u=None):
    """Peak force F_m [N] of the closed-form pulse (MODEL.md 9.1): sqrt(F_y^2 + k_p m V_1^2)."""
    return _pulse_phases(V, m, k_el, F_y, k_p, k_el if k_u is None else k_u)[3]


def elastic_plastic_duration(V, m, k_el, F_y, k_p, k_u=None):
    """Contact duration [s] of the closed-form pulse (rise to F_m plus a k_u quarter period)."""
    return _pulse_phases(V, m, k_el, F_y, k_p, k_el if k_u is None else k_u)[2]


def elastic_plastic_restitution(V, m, k_el, F_y, k_p, k_u=None):
    """Coefficient of restitution e = F_m / (V sqrt(k_u m)) (MODEL.md 9.1); impulse m V (1 + e)."""
    k_u = k_el if k_u is None else k_u
    return elastic_plastic_peak(V, m, k_el, F_y, k_p, k_u) / (V * math.sqrt(k_u * m))


def elastic_plastic_flattening(V, m, k_el, F_y, k_p, k_u=None):
    """Permanent flattening p_max - F_m/k_u [m] of the closed-form pulse (MODEL.md 9.1)."""
    k_u = k_el if k_u is None else k_u
    *_, F_m, _, p_max = _pulse_phases(V, m, k_el, F_y, k_p, k_u)
    return p_max - F_m / k_u


def half_sine_equivalent(stiffness, duration, mass):
    """(m*, k*) [kg, N/m] whose elastic half-sine equals the paper's (k_e, t_f) pulse (MODEL.md 9.1).

    m* = t_f sqrt(k_e m)/pi, k* = pi sqrt(k_e m)/t_f: amplitude V sqrt(k* m*) = V sqrt(k_e m),
    duration pi sqrt(m*/k*) = t_f.
    """
    root = math.sqrt(stiffness * mass)
    return duration * root / math.pi, math.pi * root / duration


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
