"""Elastic-plastic contact law of a non-fragmenting component (MODEL.md section 9.1).

Symbols: overlap `p` [m] of the component and the surface it meets, its largest value so
far `h` [m] (the history), elastic stiffness `k_el` [N/m], yield force `F_y` [N], hardening
`k_p` [N/m], unloading stiffness `k_u` [N/m], hardening exponent `n`. The loading envelope

    F_env(p) = k_el p                                  p <= p_y = F_y / k_el
             = F_y + k_p p_y^(1-n) (p - p_y)^n          p >  p_y

is followed while `p = h`; below it the contact unloads and re-loads elastically along
`F = F_env(h) - k_u (h - p)` and separates at `F = 0`, leaving the flattening
`h - F_env(h) / k_u`. The same functions serve the ODE states of the solver and the
closed-form pulse on a rigid target, which the tests compare.
"""

import jax.numpy as jnp


def _power(x, n):
    """`x^n` for `x >= 0` with finite derivatives at `x = 0` (where they are not used)."""
    positive = x > 0
    return jnp.where(positive, jnp.where(positive, x, 1.0) ** n, 0.0)


def envelope(p, stiffness, yield_force, hardening, exponent):
    """Loading envelope `F_env(p)` [N] of the overlap `p` [m] (0 for `p <= 0`)."""
    p = jnp.maximum(p, 0.0)
    p_y = yield_force / stiffness
    plastic = yield_force + hardening * _power(p_y, 1.0 - exponent) * _power(p - p_y, exponent)
    return jnp.where(p <= p_y, stiffness * p, plastic)


def force(p, h, stiffness, yield_force, hardening, unloading, exponent):
    """Contact force [N] at overlap `p` with history `h` (the largest overlap so far) [m]."""
    h = jnp.maximum(h, 0.0)
    return jnp.maximum(envelope(h, stiffness, yield_force, hardening, exponent) - unloading * (h - p), 0.0)


def flattening(h, stiffness, yield_force, hardening, unloading, exponent):
    """Permanent flattening `h - F_env(h) / k_u` [m] left after the contact."""
    h = jnp.maximum(h, 0.0)
    return jnp.maximum(h - envelope(h, stiffness, yield_force, hardening, exponent) / unloading, 0.0)


def _atan_ratio(x, w):
    """`atan(x w) / w`, continued to its limit `x` at `w = 0`."""
    small = w * jnp.abs(x) < 1e-4
    safe = jnp.where(small, 1.0, w)
    series = x * (1.0 - (x * w) ** 2 / 3.0)
    return jnp.where(small, series, jnp.arctan(x * safe) / safe)


def pulse_phases(velocity, mass, stiffness, yield_force, hardening, unloading):
    """Phases of the pulse on a rigid target (`n = 1`), MODEL.md 9.1.

    Returns `(tau_1, tau_2, tau_3, F_m, F_1, V_1)`: the end of the elastic rise [s], of the
    plastic rise (the peak) [s], of the elastic drop (the separation) [s], the peak force
    `F_m` [N], the force `F_1 = min(F_y, V sqrt(k_el m))` [N] and velocity `V_1` [m/s] at the
    end of the elastic rise.
    """
    amplitude = velocity * jnp.sqrt(stiffness * mass)
    w_el = jnp.sqrt(stiffness / mass)
    yields = yield_force < amplitude
    ratio = jnp.where(yields, yield_force / jnp.where(yields, amplitude, 1.0), 1.0)
    tau_1 = jnp.arcsin(jnp.clip(ratio, 0.0, 1.0)) / w_el
    f_1 = jnp.minimum(yield_force, amplitude)
    v1_sq = jnp.maximum(velocity**2 - f_1**2 / (stiffness * mass), 0.0)
    v_1 = jnp.sqrt(jnp.where(yields, v1_sq, 1.0)) * yields
    f_m = jnp.sqrt(f_1**2 + hardening * mass * v_1**2)
    w_p = jnp.sqrt(hardening / mass)
    # Plastic rise from phase asin(F_1/F_m) to pi/2: atan(w_p m V_1 / F_1) / w_p.
    tau_2 = tau_1 + _atan_ratio(mass * v_1 / f_1, w_p)
    tau_3 = tau_2 + 0.5 * jnp.pi * jnp.sqrt(mass / unloading)
    return tau_1, tau_2, tau_3, f_m, f_1, v_1


def pulse(tau, velocity, mass, stiffness, yield_force, hardening, unloading):
    """Force [N] of the elastic-plastic pulse on a rigid target at time `tau` [s] after contact.

    Closed form of MODEL.md 9.1 (`n = 1`): elastic rise `V sqrt(k_el m) sin(w_el tau)` up to
    `F_y`, plastic rise `F_m sin(w_p (tau - tau_1) + phi)` up to the peak `F_m`, elastic
    drop `F_m cos(w_u (tau - tau_2))` for a quarter period, then 0 (`w_x = sqrt(k_x / m)`).
    With `k_p = 0` the plastic rise holds `F_y`. With `F_y >= V sqrt(k_el m)` it never
    yields: the elastic half-sine (for `k_u = k_el`).
    """
    phases = pulse_phases(velocity, mass, stiffness, yield_force, hardening, unloading)
    tau_1, tau_2, tau_3, f_m, f_1, v_1 = phases
    amplitude = velocity * jnp.sqrt(stiffness * mass)
    w_el, w_p, w_u = (jnp.sqrt(k / mass) for k in (stiffness, hardening, unloading))
    rise = amplitude * jnp.sin(w_el * jnp.clip(tau, 0.0, tau_1))
    # On the plastic rise (x = tau - tau_1) F'' = -w_p^2 F, so F_m sin(w_p x + phi) is
    # F_1 cos(w_p x) + k_p V_1 sin(w_p x) / w_p, which holds F_1 at k_p = 0.
    x = jnp.clip(tau - tau_1, 0.0, tau_2 - tau_1)
    plastic = f_1 * jnp.cos(w_p * x) + hardening * v_1 * _sinc_time(x, w_p)
    drop = f_m * jnp.cos(w_u * jnp.clip(tau - tau_2, 0.0, tau_3 - tau_2))
    out = jnp.where(tau < tau_1, rise, jnp.where(tau < tau_2, plastic, drop))
    return jnp.where((tau >= 0) & (tau <= tau_3), out, 0.0)


def _sinc_time(x, w):
    """`sin(w x) / w`, continued to its limit `x` at `w = 0`."""
    small = w * jnp.abs(x) < 1e-4
    safe = jnp.where(small, 1.0, w)
    return jnp.where(small, x * (1.0 - (w * x) ** 2 / 6.0), jnp.sin(x * safe) / safe)


def pulse_restitution(velocity, mass, stiffness, yield_force, hardening, unloading):
    """Coefficient of restitution `e = F_m / (V sqrt(k_u m))` of the pulse on a rigid target."""
    f_m = pulse_phases(velocity, mass, stiffness, yield_force, hardening, unloading)[3]
    return f_m / (velocity * jnp.sqrt(unloading * mass))
