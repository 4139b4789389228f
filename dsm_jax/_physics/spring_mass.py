"""Single-body spring-mass impact models (MODEL.md section 4, Eqs. 1-4)."""

import diffrax
import jax.numpy as jnp


def one_dof_force(ts, velocity, stiffness, mass):
    """1-DoF spring-mass pulse `P = v_i sqrt(k m) sin(t sqrt(k/m))` [N] for one half period.

    **Arguments:** `ts` [s], `velocity` `v_i` [m/s], `stiffness` `k` [N/m], `mass` `m` [kg].
    Zero after the half period `pi sqrt(m/k)` (the mass leaves the spring).
    """
    ts = jnp.asarray(ts)
    omega = jnp.sqrt(stiffness / mass)
    phase = jnp.clip(ts * omega, 0.0, jnp.pi)
    return velocity * jnp.sqrt(stiffness * mass) * jnp.sin(phase)


def two_dof_hertz(
    ts,
    velocity,
    projectile_mass,
    target_mass,
    contact_stiffness,
    bending_stiffness,
    shear_stiffness,
    membrane_stiffness=0.0,
    rtol=1e-8,
    atol=1e-12,
    max_steps=16384,
):
    """2-DoF model with Hertz contact (Eqs. 1-3): projectile `m1` on an elastic target `m2`.

    $m_1 x_1'' + P = 0$, $m_2 x_2'' + k_{bs} x_2 + k_m x_2^3 - P = 0$,
    $P = k_c (x_1 - x_2)_+^{3/2}$, $1/k_{bs} = 1/k_b + 1/k_s$, starting at rest at the
    contact point with `x1' = v_i`.

    **Arguments:** `ts` [s]; `velocity` [m/s]; masses `m1`, `m2` [kg]; `contact_stiffness`
    `k_c` [N/m^1.5]; `bending_stiffness` `k_b`, `shear_stiffness` `k_s` [N/m];
    `membrane_stiffness` `k_m` [N/m^3].

    **Returns:** `(force, x1, x2)` on `ts`, force in N, displacements in m.
    """
    ts = jnp.asarray(ts, dtype=float)
    k_bs = 1.0 / (1.0 / bending_stiffness + 1.0 / shear_stiffness)

    def contact(x1, x2):
        gap = jnp.maximum(x1 - x2, 0.0)
        return contact_stiffness * gap**1.5

    def field(t, y, args):
        x1, v1, x2, v2 = y
        p = contact(x1, x2)
        return jnp.stack(
            [
                v1,
                -p / projectile_mass,
                v2,
                (p - k_bs * x2 - membrane_stiffness * x2**3) / target_mass,
            ]
        )

    y0 = jnp.stack([0.0, velocity, 0.0, 0.0]).astype(ts.dtype)
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(field),
        diffrax.Dopri5(),
        t0=0.0,
        t1=ts[-1],
        dt0=ts[-1] * 1e-4,
        y0=y0,
        saveat=diffrax.SaveAt(ts=ts),
        stepsize_controller=diffrax.PIDController(rtol=rtol, atol=atol),
        max_steps=max_steps,
    )
    x1, x2 = sol.ys[:, 0], sol.ys[:, 2]
    return contact(x1, x2), x1, x2
