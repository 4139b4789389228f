"""Bayesian posterior of a calibration: numpyro NUTS on the model's exact (reverse-mode) gradients.

The sampler works on the unconstrained coordinates `u` of the fit's bounded transform
([`to_physical`][dsm_jax._analysis.calibration.fit.to_physical]); a prior on the physical
value `x` becomes a density on `u` through the log-Jacobian `log |dx/du|`. The likelihood is
on the normalised curve error `e = (P - F) / F_peak` of each curve (the fit's residual
function, without its sample weights): white Gaussian noise with a fitted scale per curve
(`noise = "gaussian"`), or a stationary AR(1) process with a fitted scale per curve and one
fitted lag-one correlation (`noise = "ar1"`), for FE residuals that are smooth in time.
"""

import dataclasses
import warnings

import jax
import jax.numpy as jnp
import numpy as np

from ..._errors import ConfigError
from ..._io.calibration_study import PARAMETERS

#: R-hat above this, or a bulk/tail ESS below `ESS_PER_CHAIN` per chain, is reported.
RHAT_LIMIT = 1.01
ESS_PER_CHAIN = 100
#: A 5-95 % posterior interval wider than this share of the prior's is "not identifiable".
SPAN_LIMIT = 0.7
#: |correlation| above this between two parameters is reported (only a combination is fitted).
CORRELATION_LIMIT = 0.99
#: Draws used for the predictive bands and peak predictions.
BAND_DRAWS = 200


def require_extra():
    """Import numpyro and arviz, or raise a ConfigError naming the `posterior` extra."""
    try:
        import numpyro  # noqa: F401

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)  # arviz announces its 1.0 refactor
            import arviz  # noqa: F401
    except ImportError as err:
        raise ConfigError(
            f"fit.method = 'nuts' (or --posterior) needs numpyro and arviz ({err.name} is missing): "
            'pip install "dsm-jax[posterior]"'
        ) from None


def _arviz():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        import arviz

    return arviz


# --- priors on the unconstrained coordinates -----------------------------------------------


@dataclasses.dataclass(frozen=True)
class Priors:
    """Per-slot prior arrays: kind code (0 uniform, 1 log-uniform, 2 log-normal), log median, sigma."""

    lower: np.ndarray
    upper: np.ndarray
    log: np.ndarray
    kind: np.ndarray
    log_median: np.ndarray
    sigma: np.ndarray

    @classmethod
    def from_slots(cls, slots, specs) -> "Priors":
        kinds = {"uniform": 0, "log-uniform": 1, "lognormal": 2}
        by_name = {}
        for p in specs:
            by_name.setdefault(p.name, p)
        arr = lambda f: np.array([f(s) for s in slots], dtype=float)  # noqa: E731
        return cls(
            lower=arr(lambda s: s.lower),
            upper=arr(lambda s: s.upper),
            log=np.array([s.log for s in slots]),
            kind=arr(lambda s: kinds[by_name[s.name].prior]),
            log_median=arr(lambda s: np.log(by_name[s.name].prior_median or 1.0)),
            sigma=arr(lambda s: by_name[s.name].prior_sigma or 1.0),
        )

    def log_density_u(self, u):
        """log p(u) (up to a constant): the prior of `x(u)` plus `log |dx/du|`."""
        lo, hi, log = jnp.asarray(self.lower), jnp.asarray(self.upper), jnp.asarray(self.log)
        safe_lo = jnp.where(log, lo, 1.0)
        big = jnp.log(jnp.where(log, hi, 2.0)) - jnp.log(safe_lo)
        s = jax.nn.sigmoid(u)
        log_s = -jax.nn.softplus(-u)
        log_1ms = -jax.nn.softplus(u)
        lin_x = lo + (hi - lo) * s
        log_x = jnp.where(log, jnp.log(safe_lo) + big * s, jnp.log(jnp.maximum(lin_x, 1e-300)))
        log_jac = log_s + log_1ms + jnp.where(log, jnp.log(big) + log_x, jnp.log(hi - lo))
        kind = jnp.asarray(self.kind)
        z = (log_x - jnp.asarray(self.log_median)) / jnp.asarray(self.sigma)
        log_px = jnp.where(kind == 0, 0.0, jnp.where(kind == 1, -log_x, -log_x - 0.5 * z**2))
        return jnp.sum(log_px + log_jac)

    def quantiles(self, q) -> np.ndarray:
        """Prior quantiles `(len(q), p)` of the physical values, by a numerical CDF on the bounds."""
        from .fit import to_physical

        s = np.linspace(1e-6, 1 - 1e-6, 4001)
        u = np.log(s) - np.log1p(-s)
        out = np.empty((len(q), len(self.kind)))
        for i in range(len(self.kind)):
            one = dataclasses.replace(
                self, **{f.name: getattr(self, f.name)[i : i + 1] for f in dataclasses.fields(self)}
            )
            logd = np.asarray(jax.vmap(one.log_density_u)(jnp.asarray(u)[:, None]))
            dens = np.exp(logd - np.max(logd))
            # density in s = sigmoid(u): p(u) du/ds = p(u) / (s (1 - s))
            ps = dens / (s * (1 - s))
            cdf = np.concatenate([[0.0], np.cumsum(0.5 * (ps[1:] + ps[:-1]) * np.diff(s))])
            cdf /= cdf[-1]
            x = np.asarray(to_physical(jnp.asarray(u), self.lower[i], self.upper[i], self.log[i]))
            out[:, i] = np.interp(q, cdf, x)
        return out


# --- the likelihood ------------------------------------------------------------------------


def _layout(problem):
    """Per residual: its curve index and whether it starts its curve (row-major groups)."""
    cid, first = [], []
    for indices, data in zip(problem.groups, problem.data, strict=True):
        n = data.shape[1]
        for i in indices:
            cid.append(np.full(n, i))
            first.append(np.arange(n) == 0)
    return np.concatenate(cid), np.concatenate(first)


def normalisers(problem, data) -> jnp.ndarray:
    """Factors turning the fit's residuals into `(P - F) / F_peak` (the weights taken out)."""
    parts = []
    for d, scale in zip(data, problem.scale, strict=True):
        peak = jnp.max(jnp.abs(d), axis=1, keepdims=True)
        parts.append((1.0 / (scale * peak)).ravel())
    return jnp.concatenate(parts)


def _log_likelihood(e, log_sigma, rho, cid, first):
    """Gaussian (rho = 0) or stationary AR(1) log-likelihood of the normalised errors `e`."""
    prev = jnp.concatenate([jnp.zeros(1), e[:-1]])
    innovation = jnp.where(first, e, e - rho * prev)
    log_sd = log_sigma[cid] + jnp.where(first, -0.5 * jnp.log1p(-(rho**2)), 0.0)
    return jnp.sum(-0.5 * (innovation * jnp.exp(-log_sd)) ** 2 - log_sd - 0.5 * jnp.log(2 * jnp.pi))


def initial_noise(e: np.ndarray, cid: np.ndarray, first: np.ndarray, n_curves: int, ar1: bool):
    """Noise scale per curve and lag-one correlation from the errors `e` at the optimum."""
    rho = 0.0
    if ar1:
        pairs = ~first
        rho = float(
            np.clip(np.sum(e[1:][pairs[1:]] * e[:-1][pairs[1:]]) / max(np.sum(e**2), 1e-300), -0.95, 0.95)
        )
    prev = np.concatenate([[0.0], e[:-1]])
    innovation = np.where(first, e * np.sqrt(1 - rho**2), e - rho * prev)
    sigma = np.array([np.sqrt(np.mean(innovation[cid == c] ** 2)) for c in range(n_curves)])
    return np.maximum(sigma, 1e-8), rho


class Sampler:
    """NUTS over `(u, log sigma per curve, atanh rho)`, compiled once for data of one shape.

    `run(data, u_start, seed)` may be called again with other data of the same shapes (the
    potential is compiled as a function of the data: numpyro's `jit_model_args`).
    """

    def __init__(self, problem, priors: Priors, settings):
        import equinox as eqx
        import numpyro
        import numpyro.distributions as dist
        from numpyro.infer import MCMC, NUTS

        self.problem, self.priors, self.settings = problem, priors, settings
        self.ar1 = settings.noise == "ar1"
        self.cid, self.first = _layout(problem)
        p, n_curves = len(problem.slots), problem.n_curves
        cid, first, ar1 = jnp.asarray(self.cid), jnp.asarray(self.first), self.ar1
        # One compiled program for the normalised errors: numpyro initialises every run by
        # evaluating the model and its gradient outside `jit`, which would otherwise trace
        # the solver operation by operation (about 30 s a run).
        errors = eqx.filter_jit(lambda prob, u: prob.residuals(u) * normalisers(prob, prob.data))

        def model(data):
            u = numpyro.sample("u", dist.ImproperUniform(dist.constraints.real, (), (p,)))
            log_sigma = numpyro.sample(
                "log_sigma", dist.ImproperUniform(dist.constraints.real, (), (n_curves,))
            )
            z = numpyro.sample("z_rho", dist.ImproperUniform(dist.constraints.real, (), ())) if ar1 else 0.0
            rho = jnp.tanh(z)
            e = errors(eqx.tree_at(lambda q: q.data, problem, data), u)
            # priors: the study's on x, Jeffreys (flat) on log sigma, uniform on rho in (-1, 1)
            log_prior = priors.log_density_u(u) + (jnp.log1p(-(rho**2)) if ar1 else 0.0)
            numpyro.factor("log_posterior", log_prior + _log_likelihood(e, log_sigma, rho, cid, first))

        kernel = NUTS(model, dense_mass=True, target_accept_prob=settings.target_accept, max_tree_depth=8)
        self.mcmc = MCMC(
            kernel,
            num_warmup=settings.warmup,
            num_samples=settings.draws,
            num_chains=settings.chains,
            chain_method="vectorized",
            progress_bar=False,
            jit_model_args=True,
        )

    def start(self, u_opt, data, seed: int):
        """Chain starting points: the optimum (jittered by 0.05 in logit units) and its noise."""
        r = np.asarray(self.problem_with(data).residuals(jnp.asarray(u_opt)))
        e = r * np.asarray(normalisers(self.problem, data))
        sigma, rho = initial_noise(e, self.cid, self.first, self.problem.n_curves, self.ar1)
        rng = np.random.default_rng(seed)
        c = self.settings.chains
        init = {
            "u": np.asarray(u_opt)[None, :] + 0.05 * rng.standard_normal((c, len(u_opt))),
            "log_sigma": np.log(sigma)[None, :] + 0.05 * rng.standard_normal((c, sigma.size)),
        }
        if self.ar1:
            init["z_rho"] = np.arctanh(rho) + 0.05 * rng.standard_normal(c)
        return {k: jnp.asarray(v) for k, v in init.items()}

    def problem_with(self, data):
        import equinox as eqx

        return eqx.tree_at(lambda q: q.data, self.problem, tuple(jnp.asarray(d) for d in data))

    def run(self, data, u_opt, seed: int = 0) -> dict:
        """Sample; returns draws `{"u": (chains, draws, p), "sigma": (..., n_curves), "rho", "diverging"}`."""
        data = tuple(jnp.asarray(d) for d in data)
        init = self.start(u_opt, data, seed)
        self.mcmc.run(jax.random.PRNGKey(seed), data, init_params=init, extra_fields=("diverging",))
        s = self.mcmc.get_samples(group_by_chain=True)
        extra = self.mcmc.get_extra_fields(group_by_chain=True)
        u = np.asarray(s["u"])
        return {
            "u": u,
            "x": np.asarray(jax.vmap(jax.vmap(self.problem.physical))(jnp.asarray(u))),
            "sigma": np.exp(np.asarray(s["log_sigma"])),
            "rho": np.tanh(np.asarray(s["z_rho"])) if self.ar1 else np.zeros(u.shape[:2]),
            "diverging": np.asarray(extra["diverging"]),
        }


# --- summaries -----------------------------------------------------------------------------


def _var(label: str) -> str:
    """A NetCDF-safe variable name for a slot label (`k_e[motor]` -> `k_e__motor`)."""
    return label.replace("[", "__").replace("]", "")


def inference_data(draws: dict, slots, curve_names):
    """The draws as an arviz InferenceData (physical values, SI units in the attributes)."""
    az = _arviz()
    posterior = {_var(s.label): draws["x"][..., i] for i, s in enumerate(slots)}
    for c in range(len(curve_names)):
        posterior[f"sigma__{c}"] = draws["sigma"][..., c]
    if np.any(draws["rho"] != 0.0):
        posterior["rho"] = draws["rho"]
    idata = az.from_dict(posterior=posterior, sample_stats={"diverging": draws["diverging"]})
    idata.posterior.attrs["labels"] = ";".join(s.label for s in slots)
    idata.posterior.attrs["units"] = ";".join(PARAMETERS[s.name][1] for s in slots)
    idata.posterior.attrs["sigma"] = "noise scale per curve, as a fraction of the curve's peak: " + ";".join(
        curve_names
    )
    return idata


def summarise(draws: dict, idata, slots, optimum: np.ndarray, priors: Priors, curve_names, settings):
    """Posterior statistics beside the optimiser's values, diagnostics and warnings."""
    az = _arviz()
    x = draws["x"].reshape(-1, len(slots))
    rhat, ess_bulk, ess_tail = az.rhat(idata), az.ess(idata, method="bulk"), az.ess(idata, method="tail")
    prior_q = priors.quantiles([0.05, 0.95])
    messages, params = [], {}
    for i, s in enumerate(slots):
        v = _var(s.label)
        lo, med, hi = np.quantile(x[:, i], [0.05, 0.5, 0.95])
        span = float((hi - lo) / (prior_q[1, i] - prior_q[0, i]))
        diag = {"r_hat": float(rhat[v]), "ess_bulk": float(ess_bulk[v]), "ess_tail": float(ess_tail[v])}
        params[s.label] = {
            "unit": PARAMETERS[s.name][1],
            "optimum": float(optimum[i]),
            "mean": float(np.mean(x[:, i])),
            "median": float(med),
            "sd": float(np.std(x[:, i], ddof=1)),
            "interval_90": [float(lo), float(hi)],
            "prior": {"interval_90": prior_q[:, i].tolist(), "span_of_prior": span},
            **diag,
        }
        if span > SPAN_LIMIT:
            params[s.label]["identifiability"] = "not identifiable: the posterior spans most of its prior"
            messages.append(
                f"{s.label}: not identifiable from the curves: its 90 % posterior interval spans "
                f"{span:.0%} of its prior's (the prior, not the data, sets it)"
            )
        if (
            diag["r_hat"] > RHAT_LIMIT
            or min(diag["ess_bulk"], diag["ess_tail"]) < ESS_PER_CHAIN * settings.chains
        ):
            messages.append(
                f"{s.label}: the chains have not converged (R-hat {diag['r_hat']:.3f}, bulk ESS "
                f"{diag['ess_bulk']:.0f}, tail ESS {diag['ess_tail']:.0f}; want R-hat <= {RHAT_LIMIT} "
                f"and ESS >= {ESS_PER_CHAIN * settings.chains}): more draws or warmup"
            )
    corr = np.corrcoef(x.T) if len(slots) > 1 else np.ones((1, 1))
    for i in range(len(slots)):
        for j in range(i):
            if abs(corr[i, j]) > CORRELATION_LIMIT:
                messages.append(
                    f"{slots[j].label} and {slots[i].label}: posterior correlation {corr[i, j]:+.3f}: "
                    "only a combination of them is identified"
                )
    n_div = int(np.sum(draws["diverging"]))
    if n_div:
        messages.append(f"NUTS: {n_div} divergent transitions: the posterior may be biased")
    noise = {
        "model": settings.noise,
        "sigma_over_peak": {
            name: {
                "median": float(np.median(draws["sigma"][..., c])),
                "interval_90": np.quantile(draws["sigma"][..., c], [0.05, 0.95]).tolist(),
            }
            for c, name in enumerate(curve_names)
        },  # fmt: skip
    }
    if settings.noise == "ar1":
        noise["rho"] = {"median": float(np.median(draws["rho"])),
                        "interval_90": np.quantile(draws["rho"], [0.05, 0.95]).tolist()}  # fmt: skip
    report = {
        "sampler": "numpyro NUTS (dense mass matrix), warm-started at the optimiser's optimum",
        "chains": settings.chains,
        "draws": settings.draws,
        "warmup": settings.warmup,
        "divergences": n_div,
        "parameters": params,
        "correlation": {"labels": [s.label for s in slots], "matrix": corr.tolist()},
        "noise": noise,
    }
    return report, messages


def predictive(problem, draws: dict, data, seed: int = 0, n: int = BAND_DRAWS) -> list:
    """Posterior bands on each curve's grid: the model curve's and the predictive (with noise)
    5/50/95 % quantiles [N], and the data's share inside the predictive band."""
    from .fit import _model_curves

    u = draws["u"].reshape(-1, draws["u"].shape[-1])
    pick = np.linspace(0, u.shape[0] - 1, min(n, u.shape[0])).astype(int)
    r = np.asarray(jax.jit(jax.vmap(problem.residuals))(jnp.asarray(u[pick])))
    sigma = draws["sigma"].reshape(-1, draws["sigma"].shape[-1])[pick]
    rho = draws["rho"].reshape(-1)[pick]
    rng = np.random.default_rng(seed)
    curves = [
        np.stack(c) for c in zip(*[_model_curves(problem, row, problem.n_curves) for row in r], strict=True)
    ]
    peaks = {}
    for indices, d in zip(problem.groups, data, strict=True):
        for j, i in enumerate(indices):
            peaks[i] = float(np.max(np.abs(np.asarray(d)[j])))
    data_rows = {
        i: np.asarray(d)[j]
        for indices, d in zip(problem.groups, data, strict=True)
        for j, i in enumerate(indices)
    }
    out = []
    for i, model in enumerate(curves):
        noise = np.empty_like(model)
        w = rng.standard_normal(model.shape)
        noise[:, 0] = w[:, 0] / np.sqrt(1 - rho**2)
        for k in range(1, model.shape[1]):
            noise[:, k] = rho * noise[:, k - 1] + w[:, k]
        pred = model + noise * (sigma[:, i] * peaks[i])[:, None]
        band = np.quantile(model, [0.05, 0.5, 0.95], axis=0)
        pband = np.quantile(pred, [0.05, 0.5, 0.95], axis=0)
        inside = float(np.mean((data_rows[i] >= pband[0]) & (data_rows[i] <= pband[2])))
        out.append({"model": band, "predictive": pband, "inside": inside, "peaks": np.max(model, axis=1)})
    return out


def peak_predictions(model, slots, draws: dict, velocities, t_end: float, optimum, n: int = BAND_DRAWS):
    """Peak force [N] of the (unfiltered) model at other velocities over posterior draws:
    `[{velocity, optimum, median, interval_90}]`; the grid runs to `t_end` [s] scaled by
    `max(1, 100 m/s / v)` so that slower impacts keep their whole pulse."""
    from ..compare import model_force
    from .fit import _apply

    x = draws["x"].reshape(-1, len(slots))
    pick = np.linspace(0, x.shape[0] - 1, min(n, x.shape[0])).astype(int)
    xs = jnp.asarray(np.vstack([np.asarray(optimum)[None, :], x[pick]]))
    # One program for every velocity: the velocity and the grid are arguments, not constants.
    peak = jax.jit(
        jax.vmap(lambda xi, v, t: jnp.max(model_force(_apply(model, slots, xi), v, t, 0.0)), (0, None, None))
    )
    out = []
    for v in velocities:
        t = jnp.linspace(0.0, t_end * max(1.0, 100.0 / v), 1201)
        p = np.asarray(peak(xs, jnp.asarray(float(v)), t))
        q = np.quantile(p[1:], [0.05, 0.5, 0.95])
        out.append({"velocity_m_s": float(v), "optimum_N": float(p[0]), "median_N": float(q[1]),
                    "interval_90_N": [float(q[0]), float(q[2])]})  # fmt: skip
    return out
