"""Dormand-Prince 5(4) with its seven stages written out as straight-line code.

diffrax's `Dopri5` evaluates its stages in a `while` loop shared by every Runge-Kutta
method (implicit ones included). For the DSM's few-state ODE on a CPU that loop, not the
vector field, is most of a step's cost, and under `vmap` it copies the stage buffer at
every stage. [`UnrolledDopri5`][] takes the tableau, the order and the dense-output
interpolation from `diffrax.Dopri5` and only lays the stages out one after another, so
XLA fuses them; diffrax's `diffeqsolve` still drives the steps, the PID step-size
controller, the saving and the adjoint. tests/test_dopri5.py checks it against
`diffrax.Dopri5`: the same steps (to round-off in the error estimate) and solutions.
"""

from typing import ClassVar

import diffrax
import equinox.internal as eqxi
import jax.numpy as jnp
from jax import lax

_DOPRI5 = diffrax.Dopri5()
_TABLEAU = _DOPRI5.tableau
# Python floats (weakly typed), so that float32 states stay float32.
_A = [[float(a) for a in row] for row in _TABLEAU.a_lower]
_C = [float(c) for c in _TABLEAU.c]


class UnrolledDopri5(diffrax.AbstractAdaptiveSolver):
    """`diffrax.Dopri5` for ODE terms, stages unrolled (same tableau, FSAL, interpolation)."""

    term_structure: ClassVar = diffrax.AbstractTerm
    interpolation_cls: ClassVar = diffrax.Dopri5.interpolation_cls

    def order(self, terms):
        return _DOPRI5.order(terms)

    def init(self, terms, t0, t1, y0, args):
        # The vector field at the start of the next step (FSAL: the last stage's).
        return terms.vf(t0, y0, args)

    def func(self, terms, t0, y0, args):
        return terms.vf(t0, y0, args)

    def step(self, terms, t0, t1, y0, args, solver_state, made_jump):
        h = terms.contr(t0, t1)
        if made_jump is False:  # no jumps in the step-size controller: FSAL holds
            f0 = solver_state
        else:
            jumped = eqxi.unvmap_any(made_jump)
            f0 = lax.cond(jumped, lambda: terms.vf(t0, y0, args), lambda: solver_state)
        ks = [terms.prod(f0, h)]
        for a_row, c in zip(_A, _C, strict=True):
            y_stage = y0
            for a, k in zip(a_row, ks, strict=True):
                if a != 0:
                    y_stage = y_stage + a * k
            f = terms.vf(t0 + c * (t1 - t0), y_stage, args)
            ks.append(terms.prod(f, h))
        k = jnp.stack(ks)
        # The last stage is evaluated at the 5th-order solution (c = 1, a = b): y1, f(y1).
        y1 = y_stage
        y_error = jnp.tensordot(jnp.asarray(_TABLEAU.b_error, dtype=k.dtype), k, axes=1)
        dense_info = dict(y0=y0, y1=y1, k=k)
        return y1, y_error, dense_info, f, diffrax.RESULTS.successful
