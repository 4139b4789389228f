r"""Global sensitivities: Sobol first-order and total indices from Saltelli sampling.

For independent inputs `X_j` and an output `Y = f(X)` with variance `V`, the first-order
index `S_j = V[E(Y | X_j)] / V` is the share of `V` that `X_j` explains alone and the
total index `ST_j = E[V(Y | X_~j)] / V` the share it has a part in (with interactions).

Sampling (Saltelli 2010): two independent `(N, d)` matrices `A`, `B` (a scrambled Sobol
sequence in `2d` dimensions, mapped through each input's inverse CDF) and, for each `j`,
`AB_j` = `A` with column `j` from `B`: `N (d + 2)` model runs. Estimators:

$$S_j = \frac{1}{N V}\sum_n f(B)_n \big(f(AB_j)_n - f(A)_n\big), \qquad
ST_j = \frac{1}{2 N V}\sum_n \big(f(A)_n - f(AB_j)_n\big)^2$$

(Saltelli et al. 2010 for `S_j`; Jansen 1999 for `ST_j`, which Saltelli 2010 recommends), `V` the
variance of `f(A)` and `f(B)`
together. Confidence intervals: bootstrap over the `N` rows.

??? cite "References"

    Saltelli, A., Annoni, P., Azzini, I., Campolongo, F., Ratto, M., Tarantola, S. (2010).
    Variance based sensitivity analysis of model output. Design and estimator for the total
    sensitivity index. Computer Physics Communications 181, 259-270.

    Jansen, M. J. W. (1999). Analysis of variance designs for model output. Computer
    Physics Communications 117, 35-43.
"""

import dataclasses
import math
import warnings

import numpy as np
from scipy import stats
from scipy.stats import qmc

from .._errors import ConfigError
from .._solver.simulate import Scenario
from . import inputs as _inputs

#: Below this many base samples `N` the indices are rarely better than +-0.1.
MIN_SAMPLES = 64
#: A 95 % confidence half-width above this (in units of the index) triggers a warning.
MAX_HALF_WIDTH = 0.1


class SampleSizeWarning(UserWarning):
    """The Sobol sample is too small (or unbalanced) for the indices to be trusted."""


@dataclasses.dataclass(frozen=True)
class Uniform:
    """Uniform on `[low, high]` (SI units)."""

    low: float
    high: float

    def __post_init__(self):
        if not (math.isfinite(self.low) and math.isfinite(self.high)):
            raise ConfigError(f"range = [{self.low!r}, {self.high!r}]: low and high must be finite")
        if not self.high > self.low:
            raise ConfigError(
                f"range = [{self.low!r}, {self.high!r}]: high must be > low (empty or inverted)"
            )

    def ppf(self, u):
        """Inverse CDF at `u` in (0, 1)."""
        return self.low + (self.high - self.low) * np.asarray(u)

    def describe(self) -> dict:
        return {"distribution": "uniform", "low": self.low, "high": self.high}


@dataclasses.dataclass(frozen=True)
class Normal:
    """Normal with `mean` and standard deviation `std` > 0 (SI units)."""

    mean: float
    std: float

    def __post_init__(self):
        if not (math.isfinite(self.mean) and math.isfinite(self.std)):
            raise ConfigError(f"normal(mean = {self.mean!r}, std = {self.std!r}): must be finite")
        if not self.std > 0:
            raise ConfigError(f"std = {self.std!r}: must be > 0")

    def ppf(self, u):
        """Inverse CDF at `u` in (0, 1)."""
        return stats.norm.ppf(np.asarray(u), loc=self.mean, scale=self.std)

    def describe(self) -> dict:
        return {"distribution": "normal", "mean": self.mean, "std": self.std}


def check_samples(n, field: str = "samples") -> int:
    """`n` as a positive integer (`ConfigError` otherwise); warns if small or not a power of 2."""
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
        raise ConfigError(f"{field} = {n!r}: must be an integer >= 2 (base samples N; N (d + 2) model runs)")
    n = int(n)
    if n & (n - 1):
        warnings.warn(
            f"{field} = {n}: not a power of 2, which loses the balance of the Sobol sequence; "
            f"use {1 << (n - 1).bit_length()}",
            SampleSizeWarning,
            stacklevel=3,
        )
    if n < MIN_SAMPLES:
        warnings.warn(
            f"{field} = {n}: below {MIN_SAMPLES}; the indices will carry wide confidence intervals",
            SampleSizeWarning,
            stacklevel=3,
        )
    return n


def saltelli_sample(distributions, n: int, *, seed: int = 0) -> np.ndarray:
    """The `N (d + 2)` input rows `[A; B; AB_1; ...; AB_d]`, shape `(N (d + 2), d)`, in SI units.

    `distributions`: one [`Uniform`][] or [`Normal`][] per input. `A`, `B` come from a
    scrambled Sobol sequence in `2d` dimensions (`seed`), mapped by the inverse CDFs.
    """
    dists = list(distributions)
    d = len(dists)
    if d == 0:
        raise ConfigError("distributions: give at least one input")
    n = check_samples(n)
    sobol = qmc.Sobol(d=2 * d, scramble=True, seed=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # scipy's balance warning: ours is above
        u = sobol.random(n)
    u = np.clip(u, 0.5 / (1 << 30), 1 - 0.5 / (1 << 30))  # keep the normal's ppf finite
    a = np.column_stack([dist.ppf(u[:, j]) for j, dist in enumerate(dists)])
    b = np.column_stack([dist.ppf(u[:, d + j]) for j, dist in enumerate(dists)])
    blocks = [a, b]
    for j in range(d):
        ab = a.copy()
        ab[:, j] = b[:, j]
        blocks.append(ab)
    return np.concatenate(blocks)


def _estimate(f_a, f_b, f_ab):
    """S1, ST of shape `(..., d)` from `f_a`, `f_b` `(..., N)` and `f_ab` `(..., d, N)`."""
    var = np.var(np.concatenate([f_a, f_b], axis=-1), axis=-1)[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        s1 = np.mean(f_b[..., None, :] * (f_ab - f_a[..., None, :]), axis=-1) / var
        st = 0.5 * np.mean((f_a[..., None, :] - f_ab) ** 2, axis=-1) / var
    return s1, st


@dataclasses.dataclass(frozen=True)
class SobolIndices:
    """Indices of one output: `S1`, `ST` and their confidence half-widths, each `(d,)`.

    `variance` is the output's variance; all indices are NaN when it is 0 (constant output).
    """

    S1: np.ndarray
    ST: np.ndarray
    S1_conf: np.ndarray
    ST_conf: np.ndarray
    variance: float
    level: float


def sobol_indices(y, d: int, *, bootstrap: int = 1000, level: float = 0.95, seed: int = 0) -> SobolIndices:
    """Sobol indices from the outputs `y` of the rows of [`saltelli_sample`][] (`(N (d + 2),)`).

    `S1_conf`, `ST_conf` are half-widths of the `level` confidence interval, `z` times the
    standard deviation of `bootstrap` resamples of the `N` rows (`z = 1.96` at 95 %).
    """
    y = np.asarray(y, dtype=float)
    if y.ndim != 1 or d < 1 or y.size % (d + 2) or y.size < 2 * (d + 2):
        raise ConfigError(f"y: shape {y.shape} is not N (d + 2) = N x {d + 2} outputs of a Saltelli sample")
    if not np.all(np.isfinite(y)):
        raise ConfigError(f"y: {int(np.sum(~np.isfinite(y)))} non-finite outputs")
    if isinstance(bootstrap, bool) or not isinstance(bootstrap, int) or bootstrap < 2:
        raise ConfigError(f"bootstrap = {bootstrap!r}: must be an integer >= 2")
    if not 0 < level < 1:
        raise ConfigError(f"level = {level!r}: must lie in (0, 1)")
    n = y.size // (d + 2)
    y = y - y.mean()
    f_a, f_b, f_ab = y[:n], y[n : 2 * n], y[2 * n :].reshape(d, n)
    s1, st = _estimate(f_a, f_b, f_ab)
    variance = float(np.var(np.concatenate([f_a, f_b])))
    if variance == 0:
        nan = np.full(d, np.nan)
        return SobolIndices(nan, nan, nan, nan, 0.0, level)
    rng = np.random.default_rng(seed)
    boot_s1, boot_st = [], []
    batch = max(1, 4_000_000 // (n * (d + 2)))
    for start in range(0, bootstrap, batch):
        idx = rng.integers(0, n, size=(min(batch, bootstrap - start), n))
        b1, bt = _estimate(f_a[idx], f_b[idx], np.moveaxis(f_ab[:, idx], 0, 1))
        boot_s1.append(b1)
        boot_st.append(bt)
    z = stats.norm.ppf(0.5 + level / 2)
    s1_conf = z * np.std(np.concatenate(boot_s1), axis=0, ddof=1)
    st_conf = z * np.std(np.concatenate(boot_st), axis=0, ddof=1)
    return SobolIndices(s1, st, s1_conf, st_conf, variance, level)


@dataclasses.dataclass(frozen=True)
class GlobalSensitivity:
    """Sobol indices of every summary output over the input distributions."""

    inputs: tuple[str, ...]
    distributions: tuple
    samples: int
    indices: dict
    notes: dict

    def as_dict(self) -> dict:
        """JSON-ready `{output: {"S1": {input: value}, "ST": ..., "S1_conf": ..., "ST_conf": ...}}`."""

        def by_input(arr):
            return {n: (float(x) if np.isfinite(x) else None) for n, x in zip(self.inputs, arr, strict=True)}

        return {
            out: {
                "S1": by_input(ix.S1),
                "ST": by_input(ix.ST),
                "S1_conf": by_input(ix.S1_conf),
                "ST_conf": by_input(ix.ST_conf),
            }
            for out, ix in self.indices.items()
        }

    def settings(self) -> dict:
        """Sample size, runs, confidence level and the distributions (SI units)."""
        level = next(iter(self.indices.values())).level if self.indices else 0.95
        return {
            "samples": self.samples,
            "model_runs": self.samples * (len(self.inputs) + 2),
            "confidence_level": level,
            "conf": "half-width of the confidence interval (bootstrap)",
            "distributions": {n: d.describe() for n, d in zip(self.inputs, self.distributions, strict=True)},
            "notes": dict(self.notes),
        }


def _warn_wide(indices: dict) -> None:
    widest = max(
        (float(np.nanmax(np.concatenate([ix.S1_conf, ix.ST_conf]))), out)
        for out, ix in indices.items()
        if ix.variance > 0
    )
    if widest[0] > MAX_HALF_WIDTH:
        warnings.warn(
            f"Sobol indices of {widest[1]}: confidence half-width {widest[0]:.3g} > {MAX_HALF_WIDTH}; "
            "the sample is too small, raise samples",
            SampleSizeWarning,
            stacklevel=3,
        )


def global_sensitivity(
    scenario: Scenario,
    distributions: dict,
    samples: int,
    *,
    seed: int = 0,
    bootstrap: int = 1000,
    level: float = 0.95,
    ts=None,
    threshold: float | None = None,
    chunk: int = 1024,
    progress: bool = False,
    backend: str = "local",
    address: str | None = None,
) -> GlobalSensitivity:
    """Sobol indices of every summary output, evaluated in the batched path.

    **Arguments:**

    - `scenario`: the [`Scenario`][]; inputs not named keep its values.
    - `distributions`: `{input name: Uniform(...) | Normal(...)}` in SI units.
    - `samples`: base sample size `N` (a power of 2); the model runs `N (d + 2)` times.
    - `seed`: of the scrambled Sobol sequence and of the bootstrap.
    - `bootstrap`, `level`: resamples and level of the confidence intervals.
    - `ts`, `threshold`, `chunk`, `progress`: as for `evaluate_cases`.
    - `backend`: `"local"` (`evaluate_cases`) or `"ray"` (the chunks as tasks on a Ray
      cluster at `address`, default a local instance on 127.0.0.1: see `dsm_jax.run_sweep`).

    **Returns:** a [`GlobalSensitivity`][]. Outputs that are constant over the sample
    (e.g. `max_deflection_m` on a rigid target) get NaN indices and a note.

    **Raises:** `ConfigError` before any solve: unknown input, a sampled value breaking the
    input's rule (e.g. a normal reaching below 0 for `k_e`). Warns `SampleSizeWarning`.
    """
    from . import distributed

    distributed.check_backend(backend)
    names = list(distributions)
    inputs = [_inputs.resolve(name, scenario.model, "distributions") for name in names]
    dists = tuple(distributions[n] for n in names)
    for name, dist in zip(names, dists, strict=True):
        if not isinstance(dist, Uniform | Normal):
            raise ConfigError(f"distributions[{name!r}] = {dist!r}: must be Uniform or Normal")
    x = saltelli_sample(dists, samples, seed=seed)
    for j, inp in enumerate(inputs):
        _inputs.check_values(
            inp, x[:, j], scenario.model, field=f"{inp.name} (sampled from {dists[j].describe()})"
        )
    extra = {"address": address} if backend == "ray" else {}
    out = distributed.evaluate(
        backend, scenario, names, x, ts=ts, threshold=threshold, chunk=chunk, progress=progress, **extra
    )
    indices, notes = {}, {}
    for key, y in out.items():
        if key in ("impact", "valid", "force", "ts") or np.asarray(y).dtype.kind != "f":
            continue
        ix = sobol_indices(y, len(names), bootstrap=bootstrap, level=level, seed=seed)
        if ix.variance == 0:
            notes[key] = f"{key} is constant over the sample: indices undefined"
        indices[key] = ix
    _warn_wide(indices)
    return GlobalSensitivity(tuple(names), dists, int(samples), indices, notes)
