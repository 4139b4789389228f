"""Smoothed indicator functions replacing the hard switches of the sharp model (MODEL.md section 6)."""

import jax.numpy as jnp


def smooth_step(x, width):
    """A C2 step from 0 (`x <= -width/2`) to 1 (`x >= width/2`), centred on `x = 0`.

    The quintic `z^3 (10 - 15 z + 6 z^2)` has compact support, so outside the band the
    smoothed model equals the sharp one exactly; `width = 0` gives the sharp step.
    `x` is multiplied by the reciprocal of `width`: inside the solver's loop the reciprocal
    of a fixed width is computed once, before the loop, where a division would run at every
    stage (one curve with Dopri5 a sixth faster).
    """
    x = jnp.asarray(x)
    positive = width > 0
    safe = jnp.where(positive, width, 1.0)
    z = jnp.clip(x * (1.0 / safe) + 0.5, 0.0, 1.0)
    smooth = z**3 * (10.0 - 15.0 * z + 6.0 * z**2)
    return jnp.where(positive, smooth, jnp.where(x > 0, 1.0, 0.0).astype(smooth.dtype))
