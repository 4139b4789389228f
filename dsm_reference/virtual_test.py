"""Synthetic "virtual test" curves: a 1-D discrete multi-body impact model of a drone strike.

These curves are NOT FE or test data of the DSM paper (none is public). They come from this
independent, higher-fidelity model, which does not use the DSM equations: the calibration of
`dsm_jax` is fitted to them. See `reference_curves/README.md` for provenance and checks.

Model (all SI; axis `x` in the flight direction, target face at `x = y`, `y = 0` at rest;
station `s` measured from the nose, at `t = 0` station `s` sits at `x = -s` and every body moves
at `v_i`):

- Fragmenting structure (shell, battery, arms): `N` lumped nodes on a uniform grid over
  `[0, L]`, each with the mass of its tributary length of the mass-per-length distribution.
- Crushable links between neighbouring nodes, elastic-plastic (return mapping, plastic
  compression is a state: a crushed link does not spring back). Elastic stiffness
  `k = P_c / (eps_y l0)` up to the crush envelope
  `P_c [1 + A cos(2 pi z / lambda)] + kappa mu_link max(rate, 0)^2`, with `z = eps_d s_j + delta`
  the crush displacement (so the folding oscillation of fold length `lambda` runs continuously
  across links) and the last term the inertial resistance of the fold zone (it decelerates
  the material across a few links instead of one stiff collision per node). Beyond
  `delta = eps_d l0` the link is locked up (densified): it stays elastic with the virgin
  stiffness and critical damping (the debris pile does not ring). An uncrushed link carries
  tension up to `P_c`, then breaks; a crushed link carries no tension.
- Shell nodes touch the target face by penalty contact (compression only, a quarter of the
  adjacent link's stiffness in series with the load cell, critical damping).
- Motors: separate rigid bodies of length `b - a`, riding on the nodes of their window through
  elastic mounts that tear off once the mount load exceeds `m a_break`. The motor's front face
  meets the target face, or (`stacks_on`) the rear face of the motor ahead, whose position
  includes that motor's flattening (permanent set), with an elastic-plastic contact law:
  elastic loading/unloading stiffness `k_c`, yield force `F_y`, hardening envelope
  `F = F_y + K (p - F_y/k_c)^n` of the overlap `p`, elastic unloading (restitution about 0.18).
  A motor-on-motor contact is the two identical laws in series (`F_env(p/2)`, `k_c/2`).
  After the mounts tear the shell passes around the motors (no motor-shell contact).
- Target: rigid (immovable face; the load-cell stiffness in series with every contact, so the
  recorded force is the load-cell force of a massless load cell, equal to the total contact
  force), or a spring-mass-damper face (`m_t`, `k_t`, `c_t`; the recorded force is the total
  contact force on the face, the DSM's `P`).
- Explicit central-difference (velocity Verlet / leapfrog) integration; velocity-dependent
  forces use the half-step velocities. The step is a whole fraction of the output interval, at
  most `max_time_step` and at most `safety * 2 / omega_max * (sqrt(1 + zeta^2) - zeta)` (the
  damped central-difference limit), `omega_max` the Gershgorin bound of the highest natural
  frequency with the stiffest tangent of every element. Momentum is conserved exactly; the
  energy terms are accounted with the centred quadrature that is exact for the leapfrog.

Run `python dsm_reference/virtual_test.py` to regenerate every shipped curve, its metadata,
the matching DSM input files and the table of checks in the README.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

GENERATOR_NAME = "dsm_reference/virtual_test.py: 1-D discrete multi-body drone impact model"
GENERATOR_VERSION = "1.0"

HERE = Path(__file__).resolve().parents[1] / "reference_curves"

# --------------------------------------------------------------------------------------------
# inputs
# --------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Segment:
    """Fragmenting structure, uniform in `[start, end]` [m]: `mass` [kg], burst load [N]."""

    start: float
    end: float
    mass: float
    burst_load: float
    label: str = ""


@dataclasses.dataclass(frozen=True)
class Motor:
    """A non-fragmenting component (rigid body) in the window `[start, end]` [m], `mass` [kg]."""

    name: str
    start: float
    end: float
    mass: float
    stacks_on: str | None = None


@dataclasses.dataclass(frozen=True)
class MotorContact:
    """Elastic-plastic contact law of a motor's front face.

    `stiffness` `k_c` [N/m] (elastic loading and unloading), `yield_force` `F_y` [N],
    hardening envelope `F_y + hardening * (p - F_y/k_c)^exponent` [N, p in m].
    `yield_force = inf` gives a purely elastic linear contact (the integrator check).
    """

    stiffness: float = 4.0e8
    yield_force: float = 5.0e3
    hardening: float = 6.5e7
    exponent: float = 1.35


@dataclasses.dataclass(frozen=True)
class ShellModel:
    """Discretisation and crush law of the fragmenting structure."""

    nodes: int = 100  # lumped nodes on [0, L]
    fold_length: float = 4.0e-3  # lambda [m]
    fold_amplitude: float = 0.3  # A: plateau oscillates in P_c (1 +- A)
    onset_strain: float = 0.005  # eps_y: elastic strain at the crush load (sets the link stiffness)
    lockup_strain: float = 0.9  # eps_d: compression (fraction of l0) where the link locks up
    rate_coefficient: float = 2.0  # kappa: fold-zone inertial resistance kappa * mu * rate^2
    contact_damping: float = 1.0  # zeta of the node-face penalty contact (fragments do not bounce)
    contact_stiffness_factor: float = 0.25  # node-face stiffness / stiffness of the adjacent link
    lockup_damping: float = 1.0  # zeta of a locked (densified) link: the crushed pile does not ring


@dataclasses.dataclass(frozen=True)
class Target:
    """`kind = "rigid"` (immovable, load cell `load_cell_stiffness` in series with every contact)
    or `"deformable"` (face of mass `mass` [kg] on `stiffness` [N/m] and `damping` [N s/m])."""

    kind: str = "rigid"
    mass: float = 0.0
    stiffness: float = 0.0
    damping: float = 0.0
    load_cell_stiffness: float = 1.0e10


@dataclasses.dataclass(frozen=True)
class Case:
    """One virtual test: projectile, target, impact velocity and output grid."""

    name: str
    velocity: float
    length: float
    segments: tuple[Segment, ...]
    motors: tuple[Motor, ...]
    target: Target = Target()
    shell: ShellModel = ShellModel()
    contact: MotorContact = MotorContact()
    mount_break_acceleration: float = 3.0e4  # motor tears off its mount at m * a_break [m/s^2]
    mount_frequency: float = 20.0e3  # motor-on-mount natural frequency [Hz]
    duration: float = 2.0e-3  # [s]
    sample_interval: float = 1.0e-6  # [s]
    safety: float = 0.5  # dt <= safety * 2 / omega_max
    max_time_step: float = 0.5e-6  # [s] accuracy limit of the step (plastic work, contact times)
    description: str = ""
    family: str = ""


# --------------------------------------------------------------------------------------------
# the shipped cases
# --------------------------------------------------------------------------------------------

MOTOR_MASS = 42.3e-3  # kg (the paper's FE motor)
PHI = 0.25  # burst load = 1/4 yield strength x wall area (the paper's rule)
PC_YIELD = 62e6  # Pa, polycarbonate (the quadcopter presets' value)

SUBSTITUTE_SEGMENTS = (Segment(0.0, 0.120, 10.7e-3, 303.45, "PLA shell 1.5 mm"),)
SUBSTITUTE_MOTORS = (
    Motor("motor 1", 0.021, 0.045, MOTOR_MASS),
    Motor("motor 2", 0.066, 0.090, MOTOR_MASS, stacks_on="motor 1"),
)
SINGLE_MOTOR = (Motor("motor", 0.0, 0.024, MOTOR_MASS),)

PLATE = Target("deformable", mass=0.197, stiffness=2487e3, damping=40.0)
HEAVY = Target("deformable", mass=17.64, stiffness=3480.5e3, damping=448.0)


def _pc(area_mm2: float) -> float:
    return PHI * PC_YIELD * area_mm2 * 1e-6


# Layouts copied from dsm_jax/presets/quadcopter_0deg_rigid.toml and quadcopter_45deg_rigid.toml
# (as read for generator version 1.0); frozen here so that the shipped curves stay reproducible.
QUAD0_LENGTH = 0.388
QUAD0_SEGMENTS = (
    Segment(0.000, 0.033, 15e-3, _pc(55), "front motor mount (PC, 55 mm^2)"),
    Segment(0.033, 0.104, 40e-3, _pc(55), "front arm (PC, 55 mm^2)"),
    Segment(0.104, 0.284, 468.8e-3, _pc(250), "hull, top and bottom shell (PC, 250 mm^2)"),
    Segment(0.176, 0.212, 110e-3, _pc(110), "two side arms with motor mounts (PC, 110 mm^2)"),
    Segment(0.144, 0.284, 462e-3, _pc(202), "Li-Po battery pack (PC casing 202 mm^2)"),
    Segment(0.104, 0.284, 60e-3, _pc(60), "landing gear (60 mm^2)"),
    Segment(0.284, 0.355, 40e-3, _pc(55), "rear arm (PC, 55 mm^2)"),
    Segment(0.355, 0.388, 15e-3, _pc(55), "rear motor mount (PC, 55 mm^2)"),
)
QUAD0_MOTORS = (
    Motor("front motor", 0.005, 0.033, MOTOR_MASS),
    Motor("left motor", 0.180, 0.208, MOTOR_MASS),
    Motor("right motor", 0.180, 0.208, MOTOR_MASS),
    Motor("rear motor", 0.355, 0.383, MOTOR_MASS),
)
QUAD45_LENGTH = 0.2854
QUAD45_SEGMENTS = (
    Segment(0.0000, 0.0330, 30e-3, _pc(110), "two front motor mounts (PC, 110 mm^2)"),
    Segment(0.0330, 0.0800, 80e-3, _pc(110), "two front arms (PC, 110 mm^2)"),
    Segment(0.0427, 0.2427, 468.8e-3, _pc(250), "hull, top and bottom shell (PC, 250 mm^2)"),
    Segment(0.1007, 0.2407, 462e-3, _pc(202), "Li-Po battery pack (PC casing 202 mm^2)"),
    Segment(0.0527, 0.2327, 60e-3, _pc(60), "landing gear (60 mm^2)"),
    Segment(0.2054, 0.2524, 80e-3, _pc(110), "two rear arms (PC, 110 mm^2)"),
    Segment(0.2524, 0.2854, 30e-3, _pc(110), "two rear motor mounts (PC, 110 mm^2)"),
)
QUAD45_MOTORS = (
    Motor("front left motor", 0.005, 0.033, MOTOR_MASS),
    Motor("front right motor", 0.005, 0.033, MOTOR_MASS),
    Motor("rear left motor", 0.2524, 0.2804, MOTOR_MASS),
    Motor("rear right motor", 0.2524, 0.2804, MOTOR_MASS),
)
QUAD_SHELL = ShellModel(nodes=120, fold_length=6.0e-3)


def shipped_cases() -> list[Case]:
    """Every shipped virtual test (file stem = case name)."""
    cases = []
    for v in (80.0, 100.0, 120.0):
        cases.append(
            Case(
                f"motor_rigid_v{v:.0f}",
                v,
                0.024,
                (),
                SINGLE_MOTOR,
                duration=0.4e-3,
                family="motor",
                description=f"single 42.3 g motor, no carrier, on the rigid target at {v:g} m/s",
            )
        )
    for v, tag in ((90.0, "90"), (100.0, "100"), (107.4, "107")):
        cases.append(
            Case(
                f"ss_rigid_v{tag}",
                v,
                0.120,
                SUBSTITUTE_SEGMENTS,
                SUBSTITUTE_MOTORS,
                duration=2.0e-3,
                family="substitute",
                description=f"substitute structure (PLA shell 10.7 g, two 42.3 g motors) on the rigid "
                f"target at {v:g} m/s",
            )
        )
    cases.append(
        Case(
            "ss_plate_v104",
            104.2,
            0.120,
            SUBSTITUTE_SEGMENTS,
            SUBSTITUTE_MOTORS,
            target=PLATE,
            duration=3.0e-3,
            family="substitute_plate",
            description="substitute structure on the plate-like target (0.197 kg, 2487 kN/m, 40 N s/m) "
            "at 104.2 m/s",
        )
    )
    for deg, length, segs, motors in (
        (0, QUAD0_LENGTH, QUAD0_SEGMENTS, QUAD0_MOTORS),
        (45, QUAD45_LENGTH, QUAD45_SEGMENTS, QUAD45_MOTORS),
    ):
        for v in (80.0, 100.0, 150.0):
            cases.append(
                Case(
                    f"quad{deg}_rigid_v{v:.0f}",
                    v,
                    length,
                    segs,
                    motors,
                    shell=QUAD_SHELL,
                    duration=(6.0e-3 if deg == 0 else 4.5e-3),
                    family=f"quad{deg}",
                    description=f"1.38 kg quadcopter at {deg} deg on the rigid target at {v:g} m/s",
                )
            )
        cases.append(
            Case(
                f"quad{deg}_heavy_v100",
                100.0,
                length,
                segs,
                motors,
                target=HEAVY,
                shell=QUAD_SHELL,
                duration=11.0e-3,
                sample_interval=2.0e-6,
                family=f"quad{deg}_heavy",
                description=f"1.38 kg quadcopter at {deg} deg on the heavy target (17.64 kg, 3480.5 kN/m, "
                "448 N s/m) at 100 m/s",
            )
        )
    return cases


def case_by_name(name: str) -> Case:
    for case in shipped_cases():
        if case.name == name:
            return case
    raise KeyError(f"no shipped case {name!r}")


# --------------------------------------------------------------------------------------------
# discretisation
# --------------------------------------------------------------------------------------------


def _uniform_integral(segments: Sequence[Segment], a: float, b: float, which: str) -> float:
    """Integral over [a, b] of the segments' mass per length ("mass") or burst load ("burst")."""
    total = 0.0
    for seg in segments:
        lo, hi = max(a, seg.start), min(b, seg.end)
        if hi > lo:
            density = seg.mass / (seg.end - seg.start) if which == "mass" else seg.burst_load
            total += density * (hi - lo)
    return total


@dataclasses.dataclass
class _Model:
    """Arrays of the discretised case (built once, read-only during the run)."""

    n: int
    l0: float
    s: np.ndarray  # node stations [m]
    m_node: np.ndarray
    link_pc: np.ndarray
    link_k: np.ndarray
    link_mu: np.ndarray
    link_c: np.ndarray  # damping of a locked (densified) link
    link_z0: np.ndarray  # crush displacement at the start of each link: eps_d * s_j
    node_k: np.ndarray
    node_c: np.ndarray
    m_motor: np.ndarray
    l_motor: np.ndarray
    a_motor: np.ndarray
    leader: np.ndarray  # index of the motor ahead (-1: the target face)
    c_k: np.ndarray  # per motor contact: elastic stiffness
    c_fy: np.ndarray
    c_scale: np.ndarray  # 1 (face) or 0.5 (two motors in series)
    mount_motor: np.ndarray
    mount_node: np.ndarray
    mount_k: np.ndarray
    mount_rest: np.ndarray
    mount_break: np.ndarray  # per motor
    omega_max: float
    dt: float
    substeps: int


def _series(a: float, b: float) -> float:
    return a * b / (a + b)


def build(case: Case) -> _Model:
    sh = case.shell
    segs = case.segments
    has_shell = len(segs) > 0 and sum(s.mass for s in segs) > 0
    n = sh.nodes if has_shell else 0
    l0 = case.length / (n - 1) if n > 1 else case.length
    s = np.linspace(0.0, case.length, n) if n else np.zeros(0)
    m_node = np.array(
        [_uniform_integral(segs, max(0.0, x - l0 / 2), min(case.length, x + l0 / 2), "mass") for x in s]
    )
    link_pc = np.array([_uniform_integral(segs, s[j], s[j + 1], "burst") / l0 for j in range(n - 1)])
    link_mu = np.array([_uniform_integral(segs, s[j], s[j + 1], "mass") / l0 for j in range(n - 1)])
    pc_floor = 1e-3 * max(float(link_pc.max()) if n > 1 else 1.0, 1.0)
    link_k = np.maximum(link_pc, pc_floor) / (sh.onset_strain * l0)
    link_z0 = sh.lockup_strain * s[:-1] if n > 1 else np.zeros(0)
    # damping ratio zeta of the two-node element: c = 2 zeta sqrt(k m_reduced)
    m_red = m_node[:-1] * m_node[1:] / np.maximum(m_node[:-1] + m_node[1:], 1e-12) if n > 1 else np.zeros(0)
    link_c = 2.0 * sh.lockup_damping * np.sqrt(link_k * m_red)
    rigid = case.target.kind == "rigid"
    k_lc = case.target.load_cell_stiffness
    # node-face contact: stiffness of the adjacent link (fragment contact), in series with the load cell
    if n > 1:
        k_adj = np.concatenate(([link_k[0]], np.minimum(link_k[:-1], link_k[1:]), [link_k[-1]]))
    else:
        k_adj = np.full(n, 1e7)
    k_adj = sh.contact_stiffness_factor * k_adj
    node_k = np.array([_series(k, k_lc) for k in k_adj]) if rigid else k_adj.copy()
    node_c = 2.0 * sh.contact_damping * np.sqrt(node_k * np.maximum(m_node, 1e-12))

    motors = case.motors
    names = [m.name for m in motors]
    m_motor = np.array([m.mass for m in motors])
    l_motor = np.array([m.end - m.start for m in motors])
    a_motor = np.array([m.start for m in motors])
    leader = np.array([names.index(m.stacks_on) if m.stacks_on else -1 for m in motors], dtype=int)
    for i, m in enumerate(motors):
        if m.stacks_on and (m.stacks_on not in names or names.index(m.stacks_on) == i):
            raise ValueError(f"motor {m.name!r}: stacks_on = {m.stacks_on!r} names no other motor")
    c = case.contact
    c_scale = np.where(leader >= 0, 0.5, 1.0)
    c_k = np.array(
        [
            c.stiffness * sc if (ld >= 0 or not rigid) else _series(c.stiffness, k_lc)
            for ld, sc in zip(leader, c_scale, strict=True)
        ]
    )
    c_fy = np.full(len(motors), c.yield_force)

    mm, mn, mk, mr = [], [], [], []
    for i, m in enumerate(motors):
        if n == 0:
            continue
        window = np.flatnonzero((s >= m.start - 1e-12) & (s <= m.end + 1e-12))
        if window.size == 0:
            window = np.array([int(np.argmin(np.abs(s - m.start)))])
        k_total = m.mass * (2 * math.pi * case.mount_frequency) ** 2
        for j in window:
            mm.append(i)
            mn.append(int(j))
            mk.append(k_total / window.size)
            mr.append(s[j] - m.start)  # node x minus motor x at rest: (-s_j) - (-a) = a - s_j
    mount_motor = np.array(mm, dtype=int)
    mount_node = np.array(mn, dtype=int)
    mount_k = np.array(mk)
    mount_rest = -np.array(mr) if mr else np.zeros(0)
    mount_break = m_motor * case.mount_break_acceleration

    # Gershgorin bound of the highest natural frequency: omega^2 <= max_i (2 sum_e k_e) / m_i
    ksum_node = np.zeros(n)
    ksum_motor = np.zeros(len(motors))
    if n > 1:
        ksum_node[:-1] += link_k
        ksum_node[1:] += link_k
    ksum_node += node_k
    np.add.at(ksum_node, mount_node, mount_k)
    np.add.at(ksum_motor, mount_motor, mount_k)
    ksum_motor += c_k
    for i, ld in enumerate(leader):  # a stacked motor's contact also loads its leader
        if ld >= 0:
            ksum_motor[ld] += c_k[i]
    ratios = []
    if n:
        ratios.append(np.max(2 * ksum_node / np.maximum(m_node, 1e-12)))
    if len(motors):
        ratios.append(np.max(2 * ksum_motor / m_motor))
    if not rigid:
        # the face: its spring plus every contact that can press on it
        k_face = case.target.stiffness + float(np.sum(node_k)) + float(np.sum(c_k[leader < 0]))
        ratios.append(2 * k_face / case.target.mass)
    omega_max = math.sqrt(max(ratios))
    zeta = max(case.shell.contact_damping, case.shell.lockup_damping) if n else 0.0
    dt_max = case.safety * 2.0 / omega_max * (math.sqrt(1.0 + zeta**2) - zeta)  # damped central difference
    substeps = max(1, math.ceil(case.sample_interval / min(dt_max, case.max_time_step) - 1e-9))
    dt = case.sample_interval / substeps
    return _Model(
        n,
        l0,
        s,
        m_node,
        link_pc,
        link_k,
        link_mu,
        link_c,
        link_z0,
        node_k,
        node_c,
        m_motor,
        l_motor,
        a_motor,
        leader,
        c_k,
        c_fy,
        c_scale,
        mount_motor,
        mount_node,
        mount_k,
        mount_rest,
        mount_break,
        omega_max,
        dt,
        substeps,
    )


# --------------------------------------------------------------------------------------------
# the run
# --------------------------------------------------------------------------------------------


@dataclasses.dataclass
class Result:
    """Output of [`run`][]: the sampled curve and every diagnostic (SI units)."""

    case: Case
    t: np.ndarray
    force: np.ndarray
    motor_force: np.ndarray  # (n_motor, n_samples): each motor's front contact force
    checks: dict


def run(case: Case) -> Result:
    """Integrate one case; returns the force sampled every `case.sample_interval`."""
    md = build(case)
    sh, c, tgt = case.shell, case.contact, case.target
    n, nm = md.n, len(case.motors)
    nl = max(n - 1, 0)
    rigid = tgt.kind == "rigid"
    v0 = case.velocity
    dt, hdt = md.dt, 0.5 * md.dt
    steps = md.substeps * int(round(case.duration / case.sample_interval))
    n_samples = int(round(case.duration / case.sample_interval)) + 1

    # constants of the element laws
    lock = sh.lockup_strain * md.l0
    wave = 2 * math.pi / sh.fold_length
    kappa_mu = sh.rate_coefficient * md.link_mu
    link_pc_a = md.link_pc * sh.fold_amplitude
    inv_ms = 1.0 / np.maximum(md.m_node, 1e-12)
    inv_mm = 1.0 / md.m_motor if nm else np.zeros(0)
    lead = np.maximum(md.leader, 0)
    stacked = md.leader >= 0
    any_stacked = bool(np.any(stacked))
    unstacked = ~stacked
    c_py = md.c_fy / (md.c_k / md.c_scale)  # yield overlap of one motor
    has_mounts = md.mount_k.size > 0

    # state: positions, velocities, internal variables
    xs, vs = -md.s.copy(), np.full(n, v0)
    xm, vm = -md.a_motor.copy(), np.full(nm, v0)
    y = w = 0.0
    dp = np.zeros(nl)  # plastic compression of each link
    yielded = np.zeros(nl, dtype=bool)  # the link has crushed: no tension any more
    broken = np.zeros(nl, dtype=bool)  # the link has failed in tension
    pp = np.zeros(nm)  # plastic set (flattening) of each motor's front contact
    mounted = np.ones(nm, dtype=bool)

    # bookkeeping
    mom0 = float(np.sum(md.m_node) + np.sum(md.m_motor)) * v0
    ke0 = 0.5 * float(np.sum(md.m_node) + np.sum(md.m_motor)) * v0**2
    diss = dict(crush=0.0, motor_plastic=0.0, contact_damping=0.0, pile_damping=0.0, fracture=0.0)
    diss["target_damping"] = 0.0
    impulse_fine = support_impulse = 0.0
    t_contact = np.full(nm, np.nan)
    v_contact = np.full(nm, np.nan)
    t_end_contact = np.full(nm, np.nan)
    t_mount_break = np.full(nm, np.nan)
    motor_peak = np.zeros(nm)
    motor_peak_t = np.full(nm, np.nan)
    motor_impulse = np.zeros(nm)
    max_face_disp = 0.0
    t_out = np.arange(n_samples) * case.sample_interval
    f_out = np.zeros(n_samples)
    fm_out = np.zeros((nm, n_samples))

    f_link = np.zeros(nl)
    damp = np.zeros(nl)
    f_c = np.zeros(nm)
    f_node = np.zeros(n)
    pen = xs - y
    fs, fmot, face, sup = np.zeros(n), np.zeros(nm), 0.0, 0.0
    w_h = 0.0
    # centred bookkeeping (exact for the leapfrog): the work of a force F_n over a step is
    # F_n (q_n+1 - q_n-1) / 2, so the states one step back are kept
    dp_back, pp_back, pen_back, y_back = dp.copy(), pp.copy(), pen.copy(), 0.0
    g_node = np.zeros(n)  # non-elastic part of the node contact forces at t_n
    c_face = 0.0  # damper force of the target at t_n
    k_out = 1
    for step in range(steps + 1):
        if step:
            # leapfrog: half-step velocities, new positions
            vs_h = vs + hdt * fs * inv_ms
            vm_h = vm + hdt * fmot * inv_mm
            xs = xs + dt * vs_h
            xm = xm + dt * vm_h
            if not rigid:
                w_h = w + hdt * (face - sup) / tgt.mass
                y_now = y
                y = y + dt * w_h
        else:
            vs_h, vm_h = vs, vm
        f_link_prev, f_c_prev, pen_prev, damp_prev = f_link, f_c, pen, damp
        dp_now, pp_now = dp, pp
        face_prev, sup_prev = face, sup

        # --- forces at the new positions (velocity terms from the half-step velocities) ---
        fs = np.zeros(n)
        fmot = np.zeros(nm)
        if nl:
            # crushable links: elastic-plastic with a folding envelope, lock-up, no spring-back
            delta = md.l0 - (xs[:-1] - xs[1:])
            rate = vs_h[1:] - vs_h[:-1]
            trial = md.link_k * (delta - dp)
            env = md.link_pc + link_pc_a * np.cos(
                wave * (md.link_z0 + np.minimum(np.maximum(delta, 0.0), lock))
            )
            env += kappa_mu * np.maximum(rate, 0.0) ** 2
            locked = delta >= lock
            plastic = (trial > env) & ~locked
            dp_new = np.where(plastic, delta - env / md.link_k, dp)
            damp = np.where(locked, md.link_c * rate, 0.0)  # the densified pile is dissipative
            f_link = np.where(plastic, env, trial + damp)
            can_pull = ~(yielded | broken | plastic)
            snap = can_pull & (f_link < -md.link_pc)  # an uncrushed link fails in tension at P_c
            if snap.any():
                diss["fracture"] += float(np.sum(f_link[snap] ** 2 / (2 * md.link_k[snap])))
                broken = broken | snap
                can_pull = can_pull & ~snap
            f_link = np.where((f_link < 0.0) & ~can_pull, 0.0, f_link)
            damp = np.where(locked, f_link - trial, 0.0)  # the non-elastic part actually applied
            dp = dp_new
            yielded = yielded | plastic
            fs[:-1] += f_link
            fs[1:] -= f_link
        # shell nodes on the target face: penalty contact, compression only
        pen = xs - y
        f_node = np.where(pen > 0.0, np.maximum(md.node_k * pen + md.node_c * (vs_h - w_h), 0.0), 0.0)
        fs -= f_node
        face = float(f_node.sum())
        if nm:
            if has_mounts:  # motor mounts: elastic, torn off at m a_break
                stretch = (xs[md.mount_node] - xm[md.mount_motor]) - md.mount_rest
                f_mount = md.mount_k * stretch * mounted[md.mount_motor]
                total = np.bincount(md.mount_motor, f_mount, minlength=nm)
                tear = mounted & (np.abs(total) > md.mount_break)
                if tear.any():
                    gone = tear[md.mount_motor]
                    diss["fracture"] += float(np.sum(f_mount[gone] ** 2 / (2 * md.mount_k[gone])))
                    f_mount = np.where(gone, 0.0, f_mount)
                    total = np.bincount(md.mount_motor, f_mount, minlength=nm)
                    mounted = mounted & ~tear
                    t_mount_break[tear] = step * dt
                fmot += total
                fs -= np.bincount(md.mount_node, f_mount, minlength=n)
            # motor front contacts: the face, or the (flattened) rear face of the motor ahead
            ahead = np.where(stacked, xm[lead] - md.l_motor[lead], y)
            p = xm - ahead
            trial_c = md.c_k * (p - pp)
            env_c = md.c_fy + c.hardening * np.maximum(p * md.c_scale - c_py, 0.0) ** c.exponent
            plastic_c = trial_c > env_c
            pp_new = np.where(plastic_c, p - env_c / md.c_k, pp)
            f_c = np.where(plastic_c, env_c, np.maximum(trial_c, 0.0))
            pp = pp_new
            fmot -= f_c
            if any_stacked:
                fmot += np.bincount(lead[stacked], f_c[stacked], minlength=nm)
            face += float(f_c[unstacked].sum())
        sup = 0.0 if rigid else tgt.stiffness * y + tgt.damping * w_h
        g_node_new = f_node - md.node_k * np.maximum(pen, 0.0)

        if step:
            # leapfrog: second half of the velocity update
            vs = vs_h + hdt * fs * inv_ms
            vm = vm_h + hdt * fmot * inv_mm
            if not rigid:
                w = w_h + hdt * (face - sup) / tgt.mass
                max_face_disp = max(max_face_disp, abs(y))
            impulse_fine += hdt * (face_prev + face)
            support_impulse += hdt * (sup_prev + sup)
            # dissipation, centred: force at t_n times the change of its variable from t_n-1 to t_n+1
            if nl:
                # plastic work: the elastic part of the force (without the pile damper) times the flow
                diss["crush"] += 0.5 * float(np.dot(f_link_prev - damp_prev, dp - dp_back))
                # damping force at t_n+1 times the full-step rate = centred difference of delta
                diss["pile_damping"] += float(np.dot(damp, vs[1:] - vs[:-1])) * dt
            if nm:
                diss["motor_plastic"] += 0.5 * float(np.dot(f_c_prev, pp - pp_back))
            diss["contact_damping"] += 0.5 * float(np.dot(g_node, pen - pen_back))
            if not rigid:
                diss["target_damping"] += 0.5 * c_face * (y - y_back)
                y_back = y_now
            dp_back, pp_back, pen_back = dp_now, pp_now, pen_prev
            if nm:
                t = step * dt
                new = np.isnan(t_contact) & (f_c > 0.0)
                if new.any():
                    t_contact[new] = t - dt  # the overlap opened during this step
                    v_ahead = np.where(stacked, vm_h[lead], w_h)
                    v_contact[new] = (vm_h - v_ahead)[new]
                on = f_c > 0.0
                t_end_contact[on] = t
                motor_impulse += hdt * (f_c_prev + f_c)
                higher = f_c > motor_peak
                if higher.any():
                    motor_peak = np.where(higher, f_c, motor_peak)
                    motor_peak_t = np.where(higher, t, motor_peak_t)
            if step % md.substeps == 0:
                f_out[k_out] = face
                fm_out[:, k_out] = f_c
                k_out += 1
        else:
            f_out[0] = face
            fm_out[:, 0] = f_c
        g_node = g_node_new
        c_face = 0.0 if rigid else tgt.damping * w_h

    # energies left at the end
    ke = 0.5 * float(np.sum(md.m_node * vs**2) + np.sum(md.m_motor * vm**2))
    elastic = 0.0
    if nl:
        delta = md.l0 - (xs[:-1] - xs[1:])
        f_el = md.link_k * (delta - dp)
        f_el = np.where((yielded | broken) & (f_el < 0.0), 0.0, f_el)
        elastic += float(np.sum(f_el**2 / (2 * md.link_k)))
    elastic += float(np.sum(0.5 * md.node_k * np.maximum(xs - y, 0.0) ** 2))
    if has_mounts:
        stretch = (xs[md.mount_node] - xm[md.mount_motor]) - md.mount_rest
        elastic += float(np.sum(0.5 * md.mount_k * stretch**2 * mounted[md.mount_motor]))
    if nm:
        elastic += float(np.sum(f_c**2 / (2 * md.c_k)))
    end = dict(
        mom0=mom0,
        mom_end=float(np.sum(md.m_node * vs) + np.sum(md.m_motor * vm)),
        impulse_fine=impulse_fine,
        support_impulse=support_impulse,
        target_momentum=0.0 if rigid else tgt.mass * w,
        ke0=ke0,
        ke=ke,
        ke_t=0.0 if rigid else 0.5 * tgt.mass * w**2,
        e_spring_t=0.0 if rigid else 0.5 * tgt.stiffness * y**2,
        elastic=elastic,
        diss=diss,
        t_contact=t_contact,
        v_contact=v_contact,
        t_end_contact=t_end_contact,
        t_mount_break=t_mount_break,
        motor_peak=motor_peak,
        motor_peak_t=motor_peak_t,
        motor_impulse=motor_impulse,
        motor_set=pp,
        vm=vm,
        vs=vs,
        w=w,
        max_face_disp=max_face_disp,
        crushed_links=int(np.sum(yielded)),
    )
    return Result(case, t_out, f_out, fm_out, _checks(case, md, t_out, f_out, end))


# --------------------------------------------------------------------------------------------
# checks
# --------------------------------------------------------------------------------------------


def find_peaks(t, f, min_prominence=0.15, min_separation=40e-6, max_peaks=6):
    """Significant local maxima of a sampled curve: [(force, time)], in time order.

    A peak is a local maximum whose topographic prominence (height above the higher of the two
    lowest points separating it from any higher sample, or from the curve's ends) is at least
    `min_prominence` times the global maximum; peaks closer than `min_separation` keep the higher.
    """
    f = np.asarray(f, dtype=float)
    top = float(np.max(f)) if f.size else 0.0
    if top <= 0.0:
        return []
    inner = np.flatnonzero((f[1:-1] > f[:-2]) & (f[1:-1] >= f[2:])) + 1
    found = []
    for i in inner:
        higher_left = np.flatnonzero(f[:i] > f[i])
        higher_right = np.flatnonzero(f[i + 1 :] > f[i])
        col_left = (
            float(np.min(f[higher_left[-1] : i + 1])) if higher_left.size else float(np.min(f[: i + 1]))
        )
        j = i + 1 + higher_right[0] if higher_right.size else f.size
        col_right = float(np.min(f[i:j]))
        if f[i] - max(col_left, col_right) >= min_prominence * top:
            found.append(int(i))
    kept = []
    for i in sorted(found, key=lambda k: -f[k]):
        if all(abs(t[i] - t[k]) >= min_separation for k in kept):
            kept.append(i)
    kept = sorted(kept[:max_peaks])
    return [(float(f[i]), float(t[i])) for i in kept]


def _checks(case, md, t, f, b) -> dict:
    rigid = case.target.kind == "rigid"
    lost = b["mom0"] - b["mom_end"]
    impulse_samples = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(t)))
    momentum = dict(
        initial_momentum_Ns=b["mom0"],
        final_momentum_Ns=b["mom_end"],
        momentum_lost_Ns=lost,
        impulse_samples_Ns=impulse_samples,
        impulse_steps_Ns=b["impulse_fine"],
        rel_error_samples=(impulse_samples - lost) / lost,
        rel_error_steps=(b["impulse_fine"] - lost) / lost,
        statement="impulse of force_N (trapezoid on the shipped samples, and on every integration step) "
        "against the momentum lost by all projectile bodies, rebound included",
    )
    if not rigid:
        target_side = b["target_momentum"] + b["support_impulse"]
        momentum.update(
            target_momentum_end_Ns=b["target_momentum"],
            target_support_impulse_Ns=b["support_impulse"],
            target_side_rel_error=(b["impulse_fine"] - target_side) / b["impulse_fine"],
        )
        momentum["statement"] += (
            "; target side: impulse of the contact force on the face = target momentum at the end "
            "+ impulse of its spring and damper (k_t y + c_t w)"
        )
    d = b["diss"]
    accounted = b["ke"] + b["ke_t"] + b["e_spring_t"] + b["elastic"] + sum(d.values())
    energy = dict(
        initial_kinetic_J=b["ke0"],
        final_kinetic_projectile_J=b["ke"],
        final_kinetic_target_J=b["ke_t"],
        target_spring_J=b["e_spring_t"],
        elastic_left_J=b["elastic"],
        crush_dissipation_J=d["crush"],
        motor_plastic_J=d["motor_plastic"],
        pile_damping_J=d["pile_damping"],
        contact_damping_J=d["contact_damping"],
        fracture_J=d["fracture"],
        target_damping_J=d["target_damping"],
        rel_residual=(b["ke0"] - accounted) / b["ke0"],
        statement="initial kinetic = final kinetic (projectile, target) + target spring + elastic energy left "
        "(links, contacts, mounts) + crush dissipation (plastic work of the links, fold-zone rate term "
        "included) + motor flattening + damping (densified pile, node contacts, target) + fracture "
        "(links, mounts); every term computed on its own, rel_residual = (initial - sum) / initial",
    )
    motors = []
    for i, m in enumerate(case.motors):
        motors.append(
            dict(
                name=m.name,
                hits="target" if m.stacks_on is None else m.stacks_on,
                contact_time_s=_num(b["t_contact"][i]),
                contact_velocity_m_s=_num(b["v_contact"][i]),
                contact_end_s=_num(b["t_end_contact"][i]),
                peak_contact_force_N=float(b["motor_peak"][i]),
                peak_contact_time_s=_num(b["motor_peak_t"][i]),
                contact_impulse_Ns=float(b["motor_impulse"][i]),
                permanent_set_m=float(b["motor_set"][i]),
                final_velocity_m_s=float(b["vm"][i]),
                mount_torn_s=_num(b["t_mount_break"][i]),
            )
        )
    top = float(np.max(np.abs(f)))
    above = np.flatnonzero(np.abs(f) > 1e-3 * top)
    tail = np.abs(f[t >= t[-1] - 100e-6])
    closing = max(
        float(np.max(b["vs"] - b["w"], initial=-np.inf)), float(np.max(b["vm"] - b["w"], initial=-np.inf))
    )
    peaks = find_peaks(t, f)
    return dict(
        time_step_s=md.dt,
        substeps_per_sample=md.substeps,
        omega_max_rad_s=md.omega_max,
        stability_ratio=md.dt * md.omega_max / 2.0,
        stability_statement="dt = sample interval / substeps <= min(max_time_step, safety * 2 / omega_max * "
        "(sqrt(1 + zeta^2) - zeta)); omega_max: Gershgorin bound (max over bodies of sqrt(2 sum k / m)) with "
        "the stiffest tangent of every element; zeta: the largest damping ratio; stability_ratio = "
        "dt omega_max / 2 (must stay below 1)",
        peak_force_N=top,
        peak_time_s=float(t[int(np.argmax(f))]),
        peaks=[dict(force_N=p, time_s=q) for p, q in peaks],
        motors=motors,
        momentum=momentum,
        energy=energy,
        last_force_above_0p1_percent_of_peak_s=float(t[above[-1]]) if above.size else 0.0,
        tail_max_force_N=float(np.max(tail)),
        max_closing_velocity_at_end_m_s=closing,
        event_complete=bool(np.max(tail) < 1e-3 * top and closing < 0.5),
        event_complete_statement="force below 0.1 % of the peak over the last 100 us and no body closing "
        "on the target (or the motor ahead) faster than 0.5 m/s at the end",
        crushed_links=b["crushed_links"],
        max_target_displacement_m=b["max_face_disp"],
    )


def _num(x):
    return None if not np.isfinite(x) else float(x)


# --------------------------------------------------------------------------------------------
# files
# --------------------------------------------------------------------------------------------


def _inputs(case: Case) -> dict:
    md = build(case)
    tgt = case.target
    target = (
        dict(
            kind="rigid",
            load_cell_stiffness_N_m=tgt.load_cell_stiffness,
            note="immovable face; load cell in series with every contact; force_N = load-cell force",
        )
        if tgt.kind == "rigid"
        else dict(
            kind="deformable",
            mass_kg=tgt.mass,
            stiffness_N_m=tgt.stiffness,
            damping_N_s_m=tgt.damping,
            note="spring-mass-damper face; force_N = total contact force on the face",
        )
    )
    c = case.contact
    sh = case.shell
    return dict(
        velocity_m_s=case.velocity,
        length_m=case.length,
        total_mass_kg=float(sum(s.mass for s in case.segments) + sum(m.mass for m in case.motors)),
        segments=[
            dict(label=s.label, start_m=s.start, end_m=s.end, mass_kg=s.mass, burst_load_N=s.burst_load)
            for s in case.segments
        ],
        motors=[
            dict(name=m.name, start_m=m.start, end_m=m.end, mass_kg=m.mass, stacks_on=m.stacks_on)
            for m in case.motors
        ],
        target=target,
        shell_model=dict(
            nodes=md.n,
            link_length_m=md.l0 if md.n > 1 else None,
            fold_length_m=sh.fold_length,
            fold_amplitude=sh.fold_amplitude,
            onset_strain=sh.onset_strain,
            lockup_strain=sh.lockup_strain,
            rate_coefficient=sh.rate_coefficient,
            contact_damping_ratio=sh.contact_damping,
        ),
        motor_contact=dict(
            stiffness_N_m=c.stiffness,
            yield_force_N=c.yield_force,
            hardening_N_per_m_pow_n=c.hardening,
            exponent=c.exponent,
            motor_on_motor="two identical laws in series: F_env(p/2), stiffness/2",
        ),
        mount_break_acceleration_m_s2=case.mount_break_acceleration,
        mount_frequency_Hz=case.mount_frequency,
        duration_s=case.duration,
    )


def metadata(result: Result) -> dict:
    case = result.case
    return dict(
        name=case.name,
        description=case.description,
        synthetic=True,
        provenance="synthetic virtual test from a 1-D discrete multi-body impact model; NOT FE or test data "
        "of the DSM paper",
        generator=GENERATOR_NAME,
        generator_version=GENERATOR_VERSION,
        columns=dict(time_s="time since first contact [s]", force_N="force on the target [N]"),
        sampling_interval_s=case.sample_interval,
        samples=int(result.t.size),
        duration_s=float(result.t[-1]),
        filter="none",
        inputs=_inputs(case),
        checks=result.checks,
    )


def write_curve(result: Result, outdir: Path = HERE) -> tuple[Path, Path]:
    outdir = Path(outdir)
    csv = outdir / f"{result.case.name}.csv"
    meta = outdir / f"{result.case.name}.json"
    data = np.column_stack((result.t, result.force))
    np.savetxt(csv, data, delimiter=",", header="time_s,force_N", comments="", fmt=("%.7g", "%.7g"))
    meta.write_text(json.dumps(metadata(result), indent=2) + "\n", encoding="utf-8")
    return csv, meta


# --- DSM input files -------------------------------------------------------------------------

_DSM_FILES = {
    # file stem: (case family, velocity of the file, DSM k_e [kN/m], t_f [ms], curves, what it is)
    "motor": (
        "motor",
        100.0,
        "12701.2",
        "0.107",
        "motor_rigid_v80/v100/v120",
        "single 42.3 g motor on the rigid target",
    ),
    "substitute": (
        "substitute",
        100.0,
        "12701.2",
        "0.107",
        "ss_rigid_v90/v100/v107",
        "substitute structure (PLA shell 10.7 g, two 42.3 g motors in line) on the rigid target",
    ),
    "substitute_plate": (
        "substitute_plate",
        104.2,
        "12701.2",
        "0.107",
        "ss_plate_v104",
        "substitute structure on the plate-like deformable target (0.197 kg, 2487 kN/m, 40 N s/m)",
    ),
    "quadcopter_0deg": (
        "quad0",
        100.0,
        "12701.2",
        "0.107",
        "quad0_rigid_v80/v100/v150",
        "1.38 kg quadcopter, 0 deg (one motor in front), on the rigid target",
    ),
    "quadcopter_45deg": (
        "quad45",
        100.0,
        "12701.2",
        "0.107",
        "quad45_rigid_v80/v100/v150",
        "1.38 kg quadcopter, 45 deg (two motors in front), on the rigid target",
    ),
    "quadcopter_0deg_heavy": (
        "quad0_heavy",
        100.0,
        "3480.5",
        "0.204",
        "quad0_heavy_v100",
        "1.38 kg quadcopter, 0 deg, on the heavy deformable target (17.64 kg, 3480.5 kN/m, 448 N s/m)",
    ),
    "quadcopter_45deg_heavy": (
        "quad45_heavy",
        100.0,
        "3480.5",
        "0.204",
        "quad45_heavy_v100",
        "1.38 kg quadcopter, 45 deg, on the heavy deformable target (17.64 kg, 3480.5 kN/m, 448 N s/m)",
    ),
}


def _mm(x: float) -> str:
    return f"{x * 1e3:.6g} mm"


def dsm_toml(stem: str) -> str:
    """The DSM input file matching a family of virtual tests (same geometry, masses and target)."""
    family, velocity, k_e, t_f, curves, what = _DSM_FILES[stem]
    case = next(c for c in shipped_cases() if c.family == family)
    stacked = any(m.stacks_on for m in case.motors)
    assumed = [
        f"k_e = {k_e} kN/m, t_f = {t_f} ms: the DSM values of the paper and the presets, initial guesses"
    ]
    if stacked:
        assumed.append("x_plas = 8 mm: the preset value, an initial guess")
    if family.startswith("quad"):
        assumed.append(
            "layout (segments, motor windows and masses): dsm_jax/presets/quadcopter_*deg_rigid.toml as of "
            "generator version " + GENERATOR_VERSION
        )
    if case.target.kind != "rigid":
        assumed.append("target mass, stiffness and damping: the virtual test's spring-mass-damper target")
    lines = [
        f"# DSM input for the synthetic virtual tests {curves} (reference_curves/).",
        f"# Written by dsm_reference/virtual_test.py {GENERATOR_VERSION}: same geometry, masses and target as",
        "# the virtual tests; k_e, t_f (and x_plas) are the DSM's initial guesses for the calibration.",
        "[about]",
        f'description = "{what}: DSM input matching the virtual tests {curves}"',
        'source = "dsm_reference/virtual_test.py (synthetic 1-D multi-body model, NOT FE or test data of the '
        'paper); MODEL.md section 7"',
        "assumed = [",
        *[f'    "{a}",' for a in assumed],
        "]",
        "",
        "[impact]",
        f'velocity = "{velocity:g} m/s"        # the curves: {curves}',
        f'duration = "{case.duration * 1e3:g} ms"         # the virtual tests\' duration',
        f"samples = {int(round(case.duration / case.sample_interval)) + 1}                "
        f"# the virtual tests' grid ({case.sample_interval * 1e6:g} us)",
        "",
        "[projectile]",
        f'name = "{what.split(" on the ")[0]}"',
        f'length = "{_mm(case.length)}"',
    ]
    for seg in case.segments:
        lines += [
            "",
            f"[[projectile.segment]]       # {seg.label}",
            f'start = "{_mm(seg.start)}"',
            f'end = "{_mm(seg.end)}"',
            f'mass = "{seg.mass * 1e3:.6g} g"',
            f'burst_load = "{seg.burst_load:.6g} N"',
        ]
    for m in case.motors:
        lines += [
            "",
            "[[projectile.component]]",
            f'name = "{m.name}"',
            f'start = "{_mm(m.start)}"',
            f'end = "{_mm(m.end)}"',
            f'mass = "{m.mass * 1e3:.6g} g"',
            f'stiffness = "{k_e} kN/m"',
            f'contact_duration = "{t_f} ms"',
        ]
        if m.stacks_on:
            lines.append(f'stacks_on = "{m.stacks_on}"')
    lines += ["", "[model]"]
    if stacked:
        lines.append('x_plas = "8 mm"')
    lines += ['relative_velocity = "variable"', 'target_load = "full"', "", "[target]"]
    if case.target.kind == "rigid":
        lines.append('type = "rigid"')
    else:
        tgt = case.target
        lines += [
            'type = "deformable"',
            f'mass = "{tgt.mass:g} kg"',
            f'stiffness = "{tgt.stiffness * 1e-3:g} kN/m"',
            f'damping = "{tgt.damping:g} N*s/m"',
        ]
    lines += ['gamma = "90 deg"', 'xi = "0 deg"', ""]
    return "\n".join(lines)


def write_dsm_files(outdir: Path = HERE) -> list[Path]:
    paths = []
    for stem in _DSM_FILES:
        path = Path(outdir) / f"{stem}.toml"
        path.write_text(dsm_toml(stem), encoding="utf-8")
        paths.append(path)
    return paths


# --- README table ----------------------------------------------------------------------------

TABLE_BEGIN = "<!-- checks:begin (written by virtual_test.py) -->"
TABLE_END = "<!-- checks:end -->"


def checks_table(results: Sequence[Result]) -> str:
    rows = [
        "| curve | v [m/s] | dt [ns] (dt w_max/2) | peaks [kN @ ms] | motor contacts [ms] "
        "(motor peak kN) | impulse [N s] | momentum lost [N s] | error (samples / steps) "
        "| energy residual | complete |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        ch = r.checks
        peaks = ", ".join(f"{p['force_N'] / 1e3:.1f} @ {p['time_s'] * 1e3:.3f}" for p in ch["peaks"])
        motors = ", ".join(
            f"{m['contact_time_s'] * 1e3:.3f} ({m['peak_contact_force_N'] / 1e3:.1f})"
            if m["contact_time_s"] is not None
            else "none"
            for m in ch["motors"]
        )
        mo = ch["momentum"]
        rows.append(
            f"| {r.case.name} | {r.case.velocity:g} | {ch['time_step_s'] * 1e9:.0f} ({ch['stability_ratio']:.2f}) "
            f"| {peaks} | {motors or '-'} | {mo['impulse_samples_Ns']:.4f} | {mo['momentum_lost_Ns']:.4f} "
            f"| {mo['rel_error_samples']:.1e} / {mo['rel_error_steps']:.0e} | {ch['energy']['rel_residual']:.1e} "
            f"| {'yes' if ch['event_complete'] else 'no'} |"
        )
    return "\n".join(rows)


def update_readme(results: Sequence[Result], path: Path = HERE / "README.md") -> None:
    if not path.is_file():
        return
    text = path.read_text(encoding="utf-8")
    if TABLE_BEGIN not in text or TABLE_END not in text:
        return
    head, rest = text.split(TABLE_BEGIN, 1)
    _, tail = rest.split(TABLE_END, 1)
    path.write_text(
        head + TABLE_BEGIN + "\n" + checks_table(results) + "\n" + TABLE_END + tail, encoding="utf-8"
    )


def load_curve(path) -> tuple[np.ndarray, np.ndarray]:
    """A shipped curve: (time_s, force_N)."""
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return data[:, 0], data[:, 1]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", nargs="*", help="case names to regenerate (default: all)")
    parser.add_argument("--outdir", default=str(HERE), help="output folder (default: reference_curves/)")
    args = parser.parse_args(argv)
    outdir = Path(args.outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    cases = shipped_cases()
    if args.only:
        cases = [c for c in cases if c.name in set(args.only)]
    results = []
    for case in cases:
        result = run(case)
        write_curve(result, outdir)
        mo = result.checks["momentum"]
        print(
            f"{case.name:22s} peak {result.checks['peak_force_N'] / 1e3:8.2f} kN at "
            f"{result.checks['peak_time_s'] * 1e3:.3f} ms, impulse error {mo['rel_error_samples']:+.1e}, "
            f"energy residual {result.checks['energy']['rel_residual']:+.1e}, "
            f"complete {result.checks['event_complete']}"
        )
        results.append(result)
    if not args.only:
        write_dsm_files(outdir)
        if outdir.resolve() == HERE:
            update_readme(results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
