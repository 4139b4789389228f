"""The optimisers of a calibration, on the unconstrained parameters `u` of every start at once.

Compiling the differentiated solve dominates the cost of a calibration (seconds, against
milliseconds a step). So Adam, Levenberg-Marquardt (the polish after Adam, and `method =
"levenberg-marquardt"` alone) and the standard errors all use one compiled program,
[`evaluate`][]: residuals and their forward-mode Jacobian for all starts. The optimiser loops
run in Python around it (a few microseconds a step).

Why not optimistix's `LevenbergMarquardt`: measured on the 4-parameter, 8-start benchmark
(benchmarks/README.md, "Calibration"), it reached the same optimum but its whole-loop
program compiled in 59.7 s, against 18.0 s for Adam and the polish together, and it would
be a second program beside [`evaluate`][] for the same Jacobians.
"""

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from ..._solver.compile import filter_jit

#: Levenberg-Marquardt damping: initial value, factor on a rejected / accepted step, ceiling.
DAMPING = (1e-3, 4.0, 1.0 / 3.0, 1e10)
#: Initial damping from a cold start (`method = "levenberg-marquardt"`): short first steps.
#: Measured on tests/test_calibrate.py's recovery from starts 2x off: at 1e-3 the first
#: full Gauss-Newton steps throw all 6 starts onto a bound of the burst-load scale (a local
#: minimum there); at 1 two, at 1e2 four of the 6 reach the optimum.
COLD_DAMPING = 1e2


def forward_mode(problem):
    """The problem with forward-mode solves (for Jacobians)."""
    models = tuple(dataclasses.replace(m, adjoint="forward") for m in problem.models)
    return eqx.tree_at(lambda p: p.models, problem, models)


def _evaluate(problem, u):
    """Residuals `(S, n)`, Jacobian `dr/du` `(S, n, p)`, loss `(S,)` and its gradient `(S, p)`."""
    forward = forward_mode(problem)

    def one(u):
        def both(u):
            r = forward.residuals(u)
            return r, r

        jac, r = jax.jacfwd(both, has_aux=True)(u)
        return r, jac

    r, jac = jax.vmap(one)(u)
    return r, jac, jnp.sum(r**2, axis=1), 2.0 * jnp.einsum("sn,snp->sp", r, jac)


#: [`_evaluate`][] as one compiled program, kept between processes.
evaluate = filter_jit(_evaluate, kept="calibration/evaluate")


def adam(problem, u0, learning_rate: float, tolerance: float, max_steps: int, patience: int):
    """optax Adam with an exponentially decaying learning rate, every start at once.

    A start stops when its loss has not improved by a relative `tolerance` for `patience`
    steps (or turned non-finite); the loop stops when every start has.

    **Returns:** `(best loss, best u, history (steps, S), steps taken)` as numpy arrays.
    """
    optimiser = optax.adam(optax.exponential_decay(learning_rate, max_steps, decay_rate=0.02))
    update = jax.jit(optimiser.update)
    u = jnp.asarray(u0)
    state = optimiser.init(u)
    best = np.full(u.shape[0], np.inf)
    best_u = np.array(u0, dtype=float)
    stall = np.zeros(u.shape[0], dtype=int)
    history = []
    for _ in range(max_steps):
        _, _, loss, grad = evaluate(problem, u)
        loss, grad = np.asarray(loss), np.asarray(grad)
        finite = np.isfinite(loss) & np.all(np.isfinite(grad), axis=1)
        better = finite & (loss < best)
        improved = finite & (loss < best * (1.0 - tolerance))
        best_u[better] = np.asarray(u)[better]
        best[better] = loss[better]
        stall = np.where(improved, 0, np.where(finite, stall + 1, patience))
        history.append(np.where(finite, loss, np.nan))
        active = stall < patience
        if not np.any(active):
            break
        updates, state = update(jnp.asarray(np.where(finite[:, None], grad, 0.0)), state, u)
        u = jnp.where(jnp.asarray(active)[:, None], u + updates, u)
    return best, best_u, np.asarray(history), len(history)


def _damped_step(r, jac, damping):
    """Levenberg-Marquardt step `-(J'J + damping diag(J'J))^-1 J'r` (Marquardt's scaling)."""
    h = jac.T @ jac
    d = np.diag(h) + 1e-12 * max(float(np.max(np.diag(h))), 1e-300)
    step, *_ = np.linalg.lstsq(h + damping * np.diag(d), -(jac.T @ r), rcond=None)
    return step


def polish(problem, u0, tolerance: float, max_steps: int, damping: float = DAMPING[0]):
    """Levenberg-Marquardt iterations from each start on [`evaluate`][], from `damping`.

    A start stops when a step changes no `u` entry by more than `tolerance` (logit units)
    or decreases the loss by less than a relative `tolerance**2`, or when no damping gives
    a decrease.

    **Returns:** `(loss, u, r, jac, iterations)` of every start (numpy).
    """
    u = np.array(u0, dtype=float)
    r, jac, loss, _ = (np.array(a) for a in evaluate(problem, jnp.asarray(u)))
    damping = np.full(u.shape[0], float(damping))
    active = np.isfinite(loss)
    iterations = 0
    while np.any(active) and iterations < max_steps:
        iterations += 1
        step = np.zeros_like(u)
        for s in np.flatnonzero(active):
            step[s] = _damped_step(r[s], jac[s], damping[s])
        r_new, jac_new, loss_new, _ = (np.asarray(a) for a in evaluate(problem, jnp.asarray(u + step)))
        accept = active & np.isfinite(loss_new) & (loss_new < loss)
        small = np.max(np.abs(step), axis=1) <= tolerance
        slow = accept & (loss - loss_new <= tolerance**2 * loss)
        u[accept] += step[accept]
        r[accept], jac[accept], loss[accept] = r_new[accept], jac_new[accept], loss_new[accept]
        damping = np.where(accept, damping * DAMPING[2], damping * DAMPING[1])
        active &= ~(small | slow | (damping > DAMPING[3]))
    return loss, u, r, jac, iterations
