"""Calibration: fit `k_e`, `t_f`, `x_plas`, the burst-load scale (and more) to reference curves.

The free parameters are mapped through bounded transforms (a logistic, on a log scale for
positive quantities) so that every iterate respects its bounds. The loss is the squared
curve error on each reference curve's own time grid, normalised by the curve's peak; when
the data carry a filter, the model's prediction passes through the same (differentiable)
filter. Several starting points are optimised at once with `vmap` in one compiled program
(Adam with a decaying learning rate, stopped on convergence, then a Levenberg-Marquardt
polish) or with Levenberg-Marquardt alone.
"""

import dataclasses
import json
import math
import warnings
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..._curves.curve import ReferenceCurve
from ..._errors import ConfigError
from ..._io.calibration_study import PARAMETERS, CurveSpec, Study, load_study
from ..._io.config import load_config, preset
from ..._quantities import CONTACT_LAW_OF, PER_COMPONENT
from ..compare import jax_filter, model_force
from ..inputs import Input, apply, resolve
from . import optimise as _optimise

# --- parameters ---------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Slot:
    """One scalar of the optimisation vector: a parameter, possibly for one component/curve."""

    label: str
    name: str
    lower: float
    upper: float
    log: bool
    initial: float
    index: int | None = None


def _slots(
    study: Study, components: tuple[str, ...], contact: tuple[str, ...], hard: bool
) -> tuple[Slot, ...]:
    slots = []
    for p in study.parameters:
        if p.fixed:
            continue
        base = dict(name=p.name, lower=p.lower, upper=p.upper, log=p.log, initial=p.initial)
        if p.name in PER_COMPONENT:
            if not components:
                raise ConfigError(f"parameters.{p.name}: the model has no components to fit it on")
            if p.component is not None:
                if p.component not in components:
                    raise ConfigError(
                        f"parameters.{p.name}.component = {p.component!r}: no such component "
                        f"(components: {list(components)})"
                    )
                i = components.index(p.component)
                slots.append(Slot(f"{p.name}[{p.component}]", index=i, **base))
            elif p.per_component:
                law = CONTACT_LAW_OF.get(p.name)
                slots += [
                    Slot(f"{p.name}[{c}]", index=i, **base)
                    for i, c in enumerate(components)
                    if law is None or contact[i] == law
                ]
            else:
                slots.append(Slot(p.name, **base))
        elif p.name in ("k_t", "c_t", "m_t") and not hard:
            raise ConfigError(f"parameters.{p.name}: the target is rigid; {p.name} needs a deformable target")
        elif p.name == "time_shift" and p.curve is not None:
            slots.append(Slot(f"time_shift[{p.curve}]", index=p.curve, **base))
        else:
            slots.append(Slot(p.name, **base))
    labels = [s.label for s in slots]
    for s in slots:
        if labels.count(s.label) > 1:
            raise ConfigError(f"parameters: {s.label} is given twice")
    return tuple(slots)


def to_physical(u, lower, upper, log):
    """Unconstrained `u` to values inside `[lower, upper]` (logistic, optionally on a log scale)."""
    s = jax.nn.sigmoid(u)
    safe_lo = jnp.where(log, lower, 1.0)
    log_value = jnp.exp(jnp.log(safe_lo) + (jnp.log(jnp.where(log, upper, 2.0)) - jnp.log(safe_lo)) * s)
    # The clip only removes rounding (exp(log(lower)) can fall an ulp below lower).
    return jnp.clip(jnp.where(log, log_value, lower + (upper - lower) * s), lower, upper)


def to_unconstrained(x, lower, upper, log):
    """Inverse of [`to_physical`][] (values strictly inside the bounds)."""
    x, lower, upper = np.asarray(x, float), np.asarray(lower, float), np.asarray(upper, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(log, np.log(x / lower) / np.log(upper / lower), (x - lower) / (upper - lower))
    frac = np.clip(frac, 1e-6, 1 - 1e-6)
    return np.log(frac) - np.log1p(-frac)


def _apply(model, slots, values):
    """The model with the slots' values put in (time shifts are handled per curve)."""
    pairs = [(Input(s.label, s.name, None, s.index), x) for s, x in zip(slots, values, strict=True)]
    pairs = [(inp, x) for inp, x in pairs if inp.quantity != "time_shift"]
    return apply(model, None, [p[0] for p in pairs], [p[1] for p in pairs])[0]


def _fixed(study: Study, model):
    """The model with the study's fixed parameters (`value = ...`) put in."""
    names = model.projectile.components.names
    fixed = [p for p in study.parameters if p.fixed]
    for p in fixed:
        if p.component is not None and p.component not in names:
            raise ConfigError(
                f"parameters.{p.name}.component = {p.component!r}: no such component (components: {list(names)})"
            )
    inputs = [resolve(p.name if p.component is None else f"{p.name}[{p.component}]", model, f"parameters.{p.name}")
              for p in fixed]  # fmt: skip
    return apply(model, None, inputs, [p.initial for p in fixed])[0]


def _shifts(slots, values, fixed):
    shift = jnp.asarray(fixed)
    for slot, x in zip(slots, values, strict=True):
        if slot.name == "time_shift":
            shift = shift + x if slot.index is None else shift.at[slot.index].add(x)
    return shift


# --- data and model curves ----------------------------------------------------------------


def read_study_curve(spec: CurveSpec, index: int) -> ReferenceCurve:
    """Read one study curve (units from the study or the file), uniform grid, filtered if asked."""
    from ..._curves.preprocess import filter_curve, resample
    from ..._curves.readers import read_curve

    try:
        curve = read_curve(
            spec.file, time_unit=spec.time_unit, force_unit=spec.force_unit, **spec.read_options
        )
    except ConfigError as err:
        raise ConfigError(f"study.curve[{index}]: {err}") from None
    steps = np.diff(curve.t)
    if np.ptp(steps) > 1e-6 * np.mean(steps):
        curve = resample(curve, dt=float(np.median(steps)))
    curve = curve.replace(meta={**curve.meta, "velocity": spec.velocity})
    if spec.filter != "none" and not spec.data_filtered:
        curve = filter_curve(curve, spec.filter)
    return curve


# --- the fit ------------------------------------------------------------------------------


@dataclasses.dataclass
class CalibrationResult:
    """Outcome of [`calibrate`][]: fitted values (SI), curve metrics, uncertainty, history."""

    parameters: dict
    curves: list
    loss: float
    method: str
    history: list
    starts: list
    correlation: dict | None
    restitution: dict
    warnings: list
    timing: dict
    scenarios: dict = dataclasses.field(repr=False, default_factory=dict)
    plot_data: list = dataclasses.field(repr=False, default_factory=list)
    #: `method = "nuts"`: posterior statistics beside the optimum, diagnostics, bands (else None).
    posterior: dict | None = None
    #: Notes that are not warnings (what the uncertainty does not include).
    notes: list = dataclasses.field(default_factory=list)
    #: The study, the models, the units read from each curve and the dsm-jax version.
    provenance: dict = dataclasses.field(default_factory=dict)
    #: `method = "nuts"`: the draws (an arviz InferenceData) and the band plot data.
    inference_data: object = dataclasses.field(repr=False, default=None)
    posterior_plot_data: list = dataclasses.field(repr=False, default_factory=list)

    def to_dict(self) -> dict:
        return {
            "parameters": self.parameters,
            "curves": self.curves,
            "loss": self.loss,
            "method": self.method,
            "correlation": self.correlation,
            "restitution": self.restitution,
            "starts": self.starts,
            "history": self.history,
            "warnings": self.warnings,
            "notes": self.notes,
            "timing_s": self.timing,
            **({"posterior": self.posterior} if self.posterior is not None else {}),
            **self.provenance,
        }

    def write(self, folder, force: bool = False) -> Path:
        """Write `report.json` and `fit.png` into `folder` (refuses an existing one unless `force`);
        with a posterior also `posterior.nc` (the draws), `posterior_band.png`, `corner.png`
        and `trace.png`."""
        from ..._io.outputs import write_text
        from ..._plot.curves import plot_fit

        folder = _check_output(folder, force)
        write_text(folder / "report.json", json.dumps(_jsonable(self.to_dict()), indent=2) + "\n")
        plot_fit(self.plot_data, folder / "fit.png")
        if self.inference_data is not None:
            from ..._io.outputs import write_with
            from ..._plot.posterior import plot_band, plot_corner, plot_trace

            write_with(folder / "posterior.nc", lambda path: self.inference_data.to_netcdf(str(path)))
            plot_band(self.posterior_plot_data, folder / "posterior_band.png")
            plot_corner(self.inference_data, folder / "corner.png")
            plot_trace(self.inference_data, folder / "trace.png")
        return folder


def _check_output(folder, force: bool) -> Path:
    """Refuse a file, or an existing non-empty folder unless `force`."""
    from ..._io.outputs import check_folder

    return check_folder(folder, force, "output", flag="force=True")


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic | np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _initial_points(slots, settings, rng_seed):
    """The user's initial point plus `starts - 1` points spread inside the bounds (LHS or Sobol)."""
    n, p = settings.starts, len(slots)
    lower = np.array([s.lower for s in slots])
    upper = np.array([s.upper for s in slots])
    log = np.array([s.log for s in slots])
    first = to_unconstrained([s.initial for s in slots], lower, upper, log)
    if n == 1:
        return first[None, :]
    rng = np.random.default_rng(rng_seed)
    if settings.sampling == "sobol":
        from scipy.stats import qmc  # optional: Sobol needs scipy

        frac = qmc.Sobol(p, seed=rng).random(n - 1)
    else:
        frac = (np.stack([rng.permutation(n - 1) for _ in range(p)], axis=1) + rng.random((n - 1, p))) / (
            n - 1
        )
    frac = 0.05 + 0.9 * frac
    u = np.log(frac) - np.log1p(-frac)
    return np.vstack([first, u])


class _Problem(eqx.Module):
    """Residuals of all curves as a function of the unconstrained parameters."""

    models: tuple
    lower: jnp.ndarray
    upper: jnp.ndarray
    log: jnp.ndarray
    t: tuple
    data: tuple
    scale: tuple
    velocity: tuple
    fixed_shift: tuple
    slots: tuple = eqx.field(static=True)
    groups: tuple = eqx.field(static=True)
    filters: tuple = eqx.field(static=True)
    n_curves: int = eqx.field(static=True)

    def physical(self, u):
        return to_physical(u, self.lower, self.upper, self.log)

    def residuals_physical(self, x):
        shifts = _shifts(self.slots, x, jnp.zeros(self.n_curves))
        parts = []
        for g, (indices, filt) in enumerate(zip(self.groups, self.filters, strict=True)):
            model = _apply(self.models[g], self.slots, x)
            shift = shifts[jnp.asarray(indices)] + self.fixed_shift[g]
            forces = jax.vmap(model_force, in_axes=(None, 0, 0, 0))(model, self.velocity[g], self.t[g], shift)
            forces = jax.vmap(jax_filter(*filt))(forces)
            parts.append(((forces - self.data[g]) * self.scale[g]).ravel())
        return jnp.concatenate(parts)

    def residuals(self, u):
        return self.residuals_physical(self.physical(u))

    def loss(self, u):
        r = self.residuals(u)
        return jnp.sum(r**2)


def _build_problem(study: Study):
    scenarios, curves, groups = {}, [], {}
    for i, spec in enumerate(study.curves):
        key = _scenario_key(study, spec)
        if key not in scenarios:
            sc = load_config(key[1]) if key[0] == "config" else preset(key[1])
            scenarios[key] = sc.replace(model=_fixed(study, sc.model))
        curve = read_study_curve(spec, i)
        curves.append(curve)
        groups.setdefault((key, curve.t.size, round(curve.dt, 15), spec.filter), []).append(i)
    hard = {sc.model.hard for sc in scenarios.values()}
    names = {sc.model.projectile.components.names for sc in scenarios.values()}
    contact = {sc.model.projectile.components.contact for sc in scenarios.values()}
    if (len(names) > 1 or len(contact) > 1) and any(
        p.name in PER_COMPONENT and (p.component or p.per_component) for p in study.parameters
    ):
        raise ConfigError(
            "parameters: per-component parameters need every curve's model to have the same components"
        )
    slots = _slots(study, next(iter(names)), next(iter(contact)), all(hard))
    n_curves = len(curves)
    models, ts, data, scale, vel, fixed, idx, filters = [], [], [], [], [], [], [], []
    for (key, _, _dt, filt), indices in groups.items():
        cs = [curves[i] for i in indices]
        t = np.stack([c.t for c in cs])
        d = np.stack([c.force for c in cs])
        peak = np.max(np.abs(d), axis=1)
        w = 1.0 + study.fit.peak_weight * (d / peak[:, None]) ** 2
        s = np.sqrt(w / t.shape[1] / n_curves) / peak[:, None]
        models.append(scenarios[key].model)
        ts.append(jnp.asarray(t))
        data.append(jnp.asarray(d))
        scale.append(jnp.asarray(s))
        vel.append(jnp.asarray([study.curves[i].velocity for i in indices]))
        fixed.append(jnp.asarray([study.curves[i].time_shift for i in indices]))
        idx.append(tuple(indices))
        filters.append((filt, float(cs[0].dt)))
    problem = _Problem(
        models=tuple(models),
        lower=jnp.asarray([s.lower for s in slots]),
        upper=jnp.asarray([s.upper for s in slots]),
        log=jnp.asarray([s.log for s in slots]),
        t=tuple(ts),
        data=tuple(data),
        scale=tuple(scale),
        velocity=tuple(vel),
        fixed_shift=tuple(fixed),
        slots=slots,
        groups=tuple(idx),
        filters=tuple(filters),
        n_curves=n_curves,
    )
    return problem, curves, scenarios


def _uncertainty(r: np.ndarray, jac_u: np.ndarray, u: np.ndarray, slots):
    """Gauss-Newton standard errors and correlations (physical units) from the residuals `r`
    and their Jacobian `jac_u` in the unconstrained coordinates `u`, or why they cannot be given."""
    lower, upper, log = (np.array([getattr(s, k) for s in slots]) for k in ("lower", "upper", "log"))
    x = np.asarray(to_physical(jnp.asarray(u), lower, upper, log))
    sig = 1.0 / (1.0 + np.exp(-u))
    with np.errstate(divide="ignore", invalid="ignore"):
        span = np.where(log, x * np.log(upper / lower), upper - lower)
    dxdu = span * sig * (1.0 - sig)
    at_bound = sig * (1.0 - sig) < 1e-8
    jac = jac_u / np.where(at_bound, 1.0, dxdu)
    n, p = jac.shape
    widths = np.array([s.upper - s.lower for s in slots])
    scaled = jac * widths
    norms = np.linalg.norm(scaled, axis=0)
    stderr = [None] * p
    reasons = [None] * p
    if n <= p:
        return stderr, ["fewer residuals than parameters"] * p, None
    flat = (norms <= 1e-9 * max(norms.max(), 1e-300)) & ~at_bound
    for i in np.flatnonzero(at_bound):
        reasons[i] = "at a bound: no Gauss-Newton standard error (widen the bounds to get one)"
    free = ~flat & ~at_bound
    sv = np.linalg.svd(scaled[:, free], compute_uv=False) if np.any(free) else np.array([0.0])
    cond = sv[0] / sv[-1] if sv[-1] > 0 else np.inf
    for i in np.flatnonzero(flat):
        reasons[i] = "not identifiable: the curves do not depend on it"
    if cond > 1e10:
        for i in np.flatnonzero(free):
            reasons[i] = f"not identifiable: the sensitivities are (nearly) collinear (condition {cond:.2e})"
        return stderr, reasons, None
    keep = np.flatnonzero(free)
    j = jac[:, keep]
    sigma2 = float(r @ r) / (n - p)
    cov = sigma2 * np.linalg.inv(j.T @ j)
    sd = np.sqrt(np.diag(cov))
    for k, i in enumerate(keep):
        stderr[i] = float(sd[k])
    corr = cov / np.outer(sd, sd)
    labels = [slots[i].label for i in keep]
    return stderr, reasons, {"labels": labels, "matrix": corr.tolist()}


def calibrate(study_or_path, output=None, force: bool = False) -> CalibrationResult:
    """Fit the study's free parameters to its reference curves.

    **Arguments:**

    - `study_or_path`: a [`Study`][] or the path of a study file.
    - `output`: folder for `report.json` and `fit.png` (default: don't write; the CLI
      writes to the study's `output`). An existing non-empty folder needs `force=True`.

    **Returns:** a [`CalibrationResult`][].

    **Raises:** `ConfigError` for a bad study, before any fit.
    """
    import time

    from ..._curves.metrics import compare_curves

    study = study_or_path if isinstance(study_or_path, Study) else load_study(study_or_path)
    nuts = study.fit.method == "nuts"
    if nuts:
        from .posterior import require_extra

        require_extra()  # before the fit: a missing extra is named at once
    if output is not None:
        _check_output(output, force)  # before the fit, not after it
    problem, curves, scenarios = _build_problem(study)
    slots = problem.slots
    settings = study.fit
    u0 = jnp.asarray(_initial_points(slots, settings, settings.seed))
    t_start = time.perf_counter()
    polish_steps, damping = 0, _optimise.DAMPING[0]
    optimiser = settings.optimiser if nuts else settings.method
    if optimiser == "adam":
        best, best_u, history, steps = _optimise.adam(
            problem, u0, settings.learning_rate, settings.tolerance, settings.max_steps, settings.patience
        )
        polish_steps = 50 if settings.polish or nuts else 0
    else:  # Levenberg-Marquardt alone: the polish's iterations from the starts
        best, best_u, steps = np.full(u0.shape[0], np.inf), np.asarray(u0), 0
        polish_steps, damping = settings.max_steps, _optimise.COLD_DAMPING
    # The polish (or, with polish_steps = 0, one evaluation) gives residuals and Jacobians.
    polished, polished_u, r_all, jac_all, polish_steps = _optimise.polish(
        problem, np.asarray(best_u), settings.lm_tolerance, polish_steps, damping
    )
    better = np.isfinite(polished) & ~(polished >= np.asarray(best))
    best = np.where(better, polished, np.asarray(best))
    best_u = np.where(better[:, None], polished_u, np.asarray(best_u))
    if optimiser != "adam":
        steps, polish_steps, history = polish_steps, 0, best[None, :]
    elapsed = time.perf_counter() - t_start
    if not np.any(np.isfinite(best)):
        from ..._errors import SolveError

        first = np.asarray(problem.physical(u0[0]))
        shown = ", ".join(f"{sl.label} = {v:.6g}" for sl, v in zip(slots, first.tolist(), strict=True))
        raise SolveError(
            f"calibration: the solve failed (non-finite loss) at every one of {u0.shape[0]} starts, e.g. "
            f"{shown} [SI]: raise max_steps in the config's [model] or narrow the parameter bounds"
        )
    k = int(np.nanargmin(best))
    x_all = np.asarray(jax.vmap(problem.physical)(jnp.asarray(best_u)))
    x = x_all[k]
    if not better[k]:  # the polish did not improve the best start: residuals at its own point
        r_all, jac_all = (np.asarray(a) for a in _optimise.evaluate(problem, jnp.asarray(best_u))[:2])
    stderr, reasons, correlation = _uncertainty(r_all[k], jac_all[k], best_u[k], slots)
    model_curves = _model_curves(problem, r_all[k], len(curves))
    messages = []
    parameters = {}
    for i, s in enumerate(slots):
        unit = PARAMETERS[s.name][1]
        width = s.upper - s.lower
        at_bound = bool(min(x[i] - s.lower, s.upper - x[i]) < 1e-3 * width)
        if at_bound:
            messages.append(f"{s.label} = {x[i]:.6g} {unit} sits at a bound [{s.lower:.6g}, {s.upper:.6g}]")
            warnings.warn(f"calibration: {messages[-1]}", UserWarning, stacklevel=2)
        parameters[s.label] = {
            "value": float(x[i]),
            "unit": unit,
            "stderr": stderr[i],
            "initial": s.initial,
            "bounds": [s.lower, s.upper],
            "at_bound": at_bound,
            **({"identifiability": reasons[i]} if reasons[i] else {}),
            "spread": {"min": float(np.min(x_all[:, i])), "max": float(np.max(x_all[:, i]))},
        }
    for p in study.parameters:
        if p.fixed:
            label = p.name if p.component is None else f"{p.name}[{p.component}]"
            parameters[label] = {"value": p.initial, "unit": PARAMETERS[p.name][1], "stderr": None,
                                "at_bound": False, "fixed": True}  # fmt: skip
    fitted = {key: _apply(sc.model, slots, jnp.asarray(x)) for key, sc in scenarios.items()}
    shifts = np.asarray(_shifts(slots, jnp.asarray(x), jnp.zeros(len(curves))))
    curve_reports, plot_data = [], []
    for i, (spec, curve) in enumerate(zip(study.curves, curves, strict=True)):
        shift = spec.time_shift + shifts[i]
        f = model_curves[i]
        metrics = compare_curves(curve.t, f, curve)
        curve_reports.append({"file": str(spec.file), "velocity_m_s": spec.velocity, "time_shift_s": shift,
                              "filter": spec.filter, **metrics})  # fmt: skip
        plot_data.append({"label": f"{spec.file.name} ({spec.velocity:.4g} m/s)", "t": curve.t,
                          "data": curve.force, "model": f})  # fmt: skip
    restitution = {}
    for model in fitted.values():
        comp = model.projectile.components
        implied = np.asarray(comp.restitution())
        restitution.update(
            {n: float(implied[i]) for i, n in enumerate(comp.names) if comp.contact[i] == "half-sine"}
        )
    for name, e in restitution.items():
        if not 0.0 <= e <= 1.0:
            messages.append(f"implied restitution of {name} is {e:.3f}: unphysical k_e, t_f pair")
    result = CalibrationResult(
        parameters=parameters,
        curves=curve_reports,
        loss=float(best[k]),
        method=optimiser
        + (" + levenberg-marquardt polish" if optimiser == "adam" and (settings.polish or nuts) else "")
        + (" + numpyro NUTS posterior" if nuts else ""),
        history=[float(v) for v in np.nanmin(history, axis=1)] if history.size else [],
        starts=[
            {
                "loss": float(best[j]),
                "values": dict(zip([s.label for s in slots], x_all[j].tolist(), strict=True)),
            }
            for j in range(len(best))
        ],  # fmt: skip
        correlation=correlation,
        restitution=restitution,
        warnings=messages,
        timing={"fit": elapsed, "steps": steps, "polish_steps": polish_steps},
        scenarios={str(k): v for k, v in fitted.items()},
        plot_data=plot_data,
    )
    messages_before_honesty = list(result.warnings)
    _honesty(result, study, curves, scenarios)
    if nuts:
        _posterior(result, problem, best_u[k], x, study, curves, scenarios)
    for message in result.warnings[len(messages_before_honesty) :]:
        warnings.warn(f"calibration: {message}", UserWarning, stacklevel=2)
    if output is not None:
        result.write(output, force=force)
    return result


#: Below this R^2, or a peak under-predicted by more than this share, the fit is reported as poor.
R2_LIMIT = 0.9
PEAK_LIMIT = 0.10
GN_NOTE = (
    "Gauss-Newton standard errors assume the model is exact and the residuals are independent "
    "noise: they ignore model-form error and correlated FE residuals, so they understate the "
    "uncertainty (method = 'nuts' with noise = 'ar1' gives a posterior that accounts for both)"
)


def _honesty(result: CalibrationResult, study: Study, curves, scenarios) -> None:
    """Warnings on a poor fit (R^2, under-predicted peaks), unidentifiable or strongly correlated
    parameters, the Gauss-Newton note and the report's provenance, added to `result`."""
    import dsm_jax

    for c, plot in zip(result.curves, result.plot_data, strict=True):
        name = Path(c["file"]).name
        if not c["r2"] >= R2_LIMIT:
            result.warnings.append(
                f"{name}: R^2 = {c['r2']:.3f} < {R2_LIMIT}: the model does not follow this curve"
            )
        low = _low_peaks(plot["t"], plot["model"], plot["data"])
        if low:
            worst = min(low, key=lambda p: p["force_error"])
            result.warnings.append(
                f"{name}: the model under-predicts the peak at {worst['time_data_s'] * 1e3:.4g} ms by "
                f"{-worst['force_error']:.0%} (> {PEAK_LIMIT:.0%}): "
                "non-conservative for sizing"
            )
    for label, p in result.parameters.items():
        if str(p.get("identifiability", "")).startswith("not identifiable"):
            result.warnings.append(f"{label}: {p['identifiability']}")
    if result.correlation is not None:
        labels, m = result.correlation["labels"], np.asarray(result.correlation["matrix"])
        for i in range(len(labels)):
            for j in range(i):
                if abs(m[i, j]) > 0.99:
                    result.warnings.append(
                        f"{labels[j]} and {labels[i]}: Gauss-Newton correlation {m[i, j]:+.3f}: only a "
                        "combination of them is identified"
                    )
    if any(p.get("stderr") is not None for p in result.parameters.values()):
        result.notes.append(GN_NOTE)
    texts = {}
    for key in scenarios:
        texts[str(key)] = (
            Path(key[1]).read_text(encoding="utf-8") if key[0] == "config" else f"preset {key[1]}"
        )
    result.provenance = {
        "dsm_jax_version": dsm_jax.__version__,
        "study": {
            "file": str(study.source) if study.source else None,
            "text": study.source.read_text(encoding="utf-8") if study.source else None,
            "fit": dataclasses.asdict(study.fit),
        },
        "config": texts,
        "units": [
            {
                "file": str(spec.file),
                "time_unit": c.meta.get("time_unit"),
                "force_unit": c.meta.get("force_unit"),
                "units_from": c.meta.get("units_from"),
            }
            for spec, c in zip(study.curves, curves, strict=True)
        ],  # fmt: skip
    }


def _low_peaks(t, model, data) -> list:
    """The data's load peaks (and its maximum) that the model's largest force within a tenth of the
    record either side falls short of by more than `PEAK_LIMIT`: `[{"force_error", "time_data_s"}]`."""
    from ..._curves.metrics import find_peaks

    t, model, data = (np.asarray(a, float) for a in (t, model, data))
    peaks = [(p["time_s"], p["force_N"]) for p in find_peaks(t, data)]
    peaks.append((float(t[np.argmax(data)]), float(np.max(data))))
    window = 0.1 * (t[-1] - t[0])
    low = []
    for time, force in peaks:
        if force <= 0:
            continue
        near = np.abs(t - time) <= window
        error = (float(np.max(model[near])) - force) / force
        if error < -PEAK_LIMIT:
            low.append({"force_error": error, "time_data_s": time})
    return low


def _posterior(result: CalibrationResult, problem, u_opt, x_opt, study: Study, curves, scenarios) -> None:
    """NUTS from the optimum; statistics, bands, peak predictions and warnings into `result`."""
    import time

    from . import posterior as post

    settings = study.fit
    t0 = time.perf_counter()
    priors = post.Priors.from_slots(problem.slots, study.parameters)
    sampler = post.Sampler(problem, priors, settings)
    draws = sampler.run(problem.data, np.asarray(u_opt), seed=settings.seed)
    elapsed = time.perf_counter() - t0
    names = [Path(spec.file).name for spec in study.curves]
    idata = post.inference_data(draws, problem.slots, names)
    report, messages = post.summarise(draws, idata, problem.slots, x_opt, priors, names, settings)
    bands = post.predictive(problem, draws, problem.data, seed=settings.seed)
    report["curves"] = []
    plot_data = []
    for i, (spec, curve, band) in enumerate(zip(study.curves, curves, bands, strict=True)):
        data_peak = float(np.max(curve.force))
        q = np.quantile(band["peaks"], [0.05, 0.5, 0.95])
        report["curves"].append({"file": str(spec.file), "data_peak_N": data_peak,
                                 "model_peak_N": {"median": float(q[1]), "interval_90": [float(q[0]), float(q[2])]},
                                 "data_inside_predictive_90": band["inside"]})  # fmt: skip
        plot_data.append({"label": f"{names[i]} ({spec.velocity:.4g} m/s)", "t": curve.t, "data": curve.force,
                          **{k: band[k] for k in ("model", "predictive")}})  # fmt: skip
    if settings.predict_velocities:
        key = _scenario_key(study, study.curves[0])
        t_end = max(float(c.t[-1] - c.t[0]) for c in curves)
        model = scenarios[key].model
        report["peak_force_at"] = post.peak_predictions(
            model, problem.slots, draws, settings.predict_velocities, t_end, x_opt
        )
    report["time_s"] = elapsed
    result.posterior = report
    result.warnings.extend(messages)
    result.inference_data = idata
    result.posterior_plot_data = plot_data
    result.timing["posterior"] = elapsed


def _model_curves(problem: _Problem, r: np.ndarray, n_curves: int) -> list:
    """The fitted (filtered) model force of each curve, recovered from the residuals
    `r = (model - data) * scale` (the weights are positive), in the study's curve order."""
    out, k = [None] * n_curves, 0
    for indices, data, scale in zip(problem.groups, problem.data, problem.scale, strict=True):
        data, scale = np.asarray(data), np.asarray(scale)
        rows = r[k : k + data.size].reshape(data.shape)
        k += data.size
        for j, i in enumerate(indices):
            out[i] = data[j] + rows[j] / scale[j]
    return out


def _scenario_key(study: Study, spec: CurveSpec):
    if spec.config:
        return ("config", str(spec.config))
    if spec.preset:
        return ("preset", spec.preset)
    return ("config", str(study.config)) if study.config else ("preset", study.preset)
