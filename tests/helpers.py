"""Shared builders for the tests: the substitute structure and the bridge to the sharp reference.

`case_from_model` turns a `DroneStrikeModel` into the plain dict of
`dsm_reference.sharp.sharp_simulate`, so that every comparison runs the *same* inputs through
the smoothed JAX model and the independent event-based scipy model.
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax.numpy as jnp
import numpy as np

import dsm_jax

# --- the substitute structure (MODEL.md section 7, examples/substitute_k6.toml) -------------

SUB_LENGTH = 0.120  # m
SUB_SHELL_MASS = 10.7e-3  # kg, PLA shell
SUB_BURST_LOAD = 303.45  # N, gives v_ls = 82.5 m/s with the shell mass
MOTOR_MASS = 42.3e-3  # kg
MOTOR_STIFFNESS = 12701.2e3  # N/m
MOTOR_DURATION = 0.107e-3  # s
MOTOR_1 = (0.021, 0.045)  # window [a, b] in m
MOTOR_2 = (0.066, 0.090)
X_PLAS = 8e-3  # m
K6_VELOCITY = 107.4  # m/s (test K6)

#: Deformable target of the hard-impact checks (the brief's plate: m_t, k_t, c_t).
PLATE = dict(mass=0.197, stiffness=2487e3, damping=40.0)


def motor(name, window, stacks_on=None, **changes):
    """One substitute motor as a `dsm_jax.Component` (changes override the paper's values)."""
    values = dict(
        name=name,
        start=window[0],
        end=window[1],
        mass=MOTOR_MASS,
        stiffness=MOTOR_STIFFNESS,
        contact_duration=MOTOR_DURATION,
        stacks_on=stacks_on,
    )
    values.update(changes)
    return dsm_jax.Component(**values)


def substitute_projectile(**kwargs):
    """The substitute structure: one uniform PLA segment over L and two motors, motor 2 on motor 1."""
    return dsm_jax.make_projectile(
        length=SUB_LENGTH,
        segments=[dsm_jax.Segment(0.0, SUB_LENGTH, SUB_SHELL_MASS, SUB_BURST_LOAD)],
        components=[motor("motor 1", MOTOR_1), motor("motor 2", MOTOR_2, stacks_on="motor 1")],
        name="substitute structure",
        **kwargs,
    )


def plate_target(**changes):
    values = dict(PLATE)
    values.update(changes)
    return dsm_jax.DeformableTarget(**values)


def substitute_model(target="rigid", projectile=None, **model_kwargs):
    """DroneStrikeModel of the substitute structure on a rigid target or on the plate."""
    if target == "rigid":
        target = dsm_jax.RigidTarget()
    elif target == "deformable":
        target = plate_target()
    model_kwargs.setdefault("x_plas", X_PLAS)
    return dsm_jax.DroneStrikeModel(
        projectile if projectile is not None else substitute_projectile(), target, **model_kwargs
    )


def with_options(model, **static):
    """A copy of `model` with static options changed (rtol, atol, max_steps, relative_velocity, ...)."""
    return dataclasses.replace(model, **static)


def starved(model):
    """`model` with too few steps for the substitute, even on the retry with `RETRY_STEPS` times
    as many: 16 (128) steps where its tolerances tightened to rtol = 1e-12 need ~1,000."""
    return dataclasses.replace(model, max_steps=16, rtol=1e-12, atol=1e-14)


def set_leaf(model, where, value):
    """`eqx.tree_at` that keeps the leaf's dtype, shape and weak type (so nothing recompiles)."""
    old = where(model)
    if np.ndim(value) == 0:
        new = jnp.zeros_like(old) + float(value)  # a Python float keeps dtype and weak type
    else:
        new = jnp.asarray(value, dtype=old.dtype).reshape(old.shape)
    return eqx.tree_at(where, model, new)


# --- bridge to the sharp reference ----------------------------------------------------------


def _structure_to_case(structure):
    """Segments (and if needed one table) of the sharp reference for a FragmentingStructure.

    The library stores mu(s) and P_c(s) as a sum of linear pieces [lo_k, hi_k) with end
    values (mu_lo, mu_hi), (pc_lo, pc_hi). Pieces whose two end values agree are uniform
    segments. If every piece is uniform the case gets segments only (no table).

    Otherwise the sum G(s) of all pieces is written exactly as T(s) + R(s): T the continuous
    piecewise-linear function with G's slopes (the reference's table; its nodes are all
    piece ends, interior nodes are only kinks), R = G - T piecewise constant between
    consecutive breakpoints (uniform segments, possibly negative). T is shifted to be
    non-negative everywhere, because the reference clips the table's uncrushed mass at 0.
    """
    lo, hi, mu_lo, mu_hi, pc_lo, pc_hi = (
        np.asarray(getattr(structure, k), dtype=float)
        for k in ("lo", "hi", "mu_lo", "mu_hi", "pc_lo", "pc_hi")
    )
    keep = hi > lo
    lo, hi, mu_lo, mu_hi, pc_lo, pc_hi = (a[keep] for a in (lo, hi, mu_lo, mu_hi, pc_lo, pc_hi))
    uniform = (mu_lo == mu_hi) & (pc_lo == pc_hi)
    if np.all(uniform):
        segments = [
            (a, b, m * (b - a), p)
            for a, b, m, p in zip(lo, hi, mu_lo, pc_lo, strict=True)
            if m != 0 or p != 0
        ]
        return segments, None

    width = hi - lo
    mu_slope = (mu_hi - mu_lo) / width
    pc_slope = (pc_hi - pc_lo) / width
    nodes = np.unique(np.concatenate((lo, hi)))

    def ramp(x, slope):  # T(x) = sum_k slope_k * (clip(x, lo_k, hi_k) - lo_k)
        x = np.asarray(x, dtype=float)[..., None]
        return np.sum(slope * (np.clip(x, lo, hi) - lo), axis=-1)

    def pieces(x, v_lo, v_hi):  # G(x), right-continuous like the library
        x = np.asarray(x, dtype=float)[..., None]
        inside = (x >= lo) & (x < hi)
        return np.sum(np.where(inside, v_lo + (v_hi - v_lo) * (x - lo) / width, 0.0), axis=-1)

    mu_t, pc_t = ramp(nodes, mu_slope), ramp(nodes, pc_slope)
    mu_shift, pc_shift = max(0.0, -mu_t.min()), max(0.0, -pc_t.min())
    mu_t, pc_t = mu_t + mu_shift, pc_t + pc_shift
    mids = 0.5 * (nodes[1:] + nodes[:-1])
    mu_r = pieces(mids, mu_lo, mu_hi) - (ramp(mids, mu_slope) + mu_shift)
    pc_r = pieces(mids, pc_lo, pc_hi) - (ramp(mids, pc_slope) + pc_shift)
    segments = []
    for a, b, m, p in zip(nodes[:-1], nodes[1:], mu_r, pc_r, strict=True):
        scale_m = 1e-13 * max(np.abs(mu_t).max(), np.abs(mu_lo).max(), 1.0)
        scale_p = 1e-13 * max(np.abs(pc_t).max(), np.abs(pc_lo).max(), 1.0)
        m = 0.0 if abs(m) < scale_m else m
        p = 0.0 if abs(p) < scale_p else p
        if m != 0.0 or p != 0.0:
            segments.append((a, b, m * (b - a), p))
    # Outside [nodes[0], nodes[-1]] both G and the reference's table are 0 (np.interp with
    # left = right = 0); inside, the residual segments cancel the shift wherever G = 0.
    return segments, (nodes, mu_t, pc_t)


def case_from_model(model) -> dict:
    """The sharp-reference dict (dsm_reference.sharp.sharp_simulate) of a DroneStrikeModel."""
    proj = model.projectile
    structure = proj.structure
    segments, table = _structure_to_case(structure)
    comp = proj.components
    offsets = np.asarray(comp.offsets(model.x_plas), dtype=float)
    components = []
    for i in range(comp.count):
        c = dict(
            start=float(comp.start[i]),
            length=float(comp.end[i] - comp.start[i]),
            plastic_offset=float(offsets[i]),
            mass=float(comp.mass[i]),
            stiffness=float(comp.stiffness[i]),
            duration=float(comp.duration[i]),
            contact=comp.contact[i],
            stacks_on=None if comp.base[i] < 0 else comp.base[i],
        )
        if comp.contact[i] == "elastic-plastic":
            c.update(
                yield_force=float(comp.yield_force[i]),
                hardening=float(comp.hardening[i]),
                unloading_stiffness=float(comp.unloading_stiffness[i]),
                hardening_exponent=float(comp.exponent[i]),
            )
        components.append(c)
    tgt = model.target
    if model.hard:
        target = dict(
            type="deformable",
            mass=float(tgt.mass),
            stiffness=float(tgt.stiffness),
            damping=float(tgt.damping),
        )
    else:
        target = dict(type="rigid")
    case = dict(
        length=float(proj.length),
        segments=segments,
        components=components,
        target=target,
        gamma=float(tgt.gamma),
        xi=float(tgt.xi),
        relative_velocity=model.relative_velocity,
        target_load=model.target_load,
        mass_scale=float(structure.mass_scale),
        burst_scale=float(structure.burst_scale),
        stacking=model.stacking,
        stack_hardening=float(model.stack_hardening),
    )
    if table is not None:
        case["table"] = table
    return case


def max_rel_error(force, reference):
    """max |force - reference| / max |reference| (the error relative to the peak)."""
    force, reference = np.asarray(force), np.asarray(reference)
    return float(np.max(np.abs(force - reference)) / np.max(np.abs(reference)))


def error_within_one_sample(force, reference):
    """max_j min_{|j' - j| <= 1} |force_j - reference_j'| / max(reference).

    A jump of the burst load lands on one output sample or the next as its time moves by
    rounding (or by the smoothing); this metric does not count that as an error.
    """
    force, reference = np.asarray(force), np.asarray(reference)
    padded = np.concatenate([reference[:1], reference, reference[-1:]])
    neighbours = np.stack([padded[:-2], padded[1:-1], padded[2:]])
    return np.max(np.min(np.abs(neighbours - force), axis=0)) / np.max(reference)
