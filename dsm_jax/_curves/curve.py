"""Reference force-time curves (FE or test) in SI units, with their provenance."""

import dataclasses
import warnings

import numpy as np

from .._errors import ConfigError, CurveWarning


@dataclasses.dataclass(frozen=True)
class ReferenceCurve:
    """A measured or simulated force-time curve.

    - `t`: time [s], strictly increasing, float64.
    - `force`: contact force [N], float64, same shape as `t`.
    - `meta`: provenance: `source` (file), `format`, `velocity` [m/s] if known, the units
      of the original file, `component`/`side` picked, `sign`, `filter` applied, ...
    """

    t: np.ndarray
    force: np.ndarray
    meta: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        t = np.asarray(self.t, dtype=np.float64)
        f = np.asarray(self.force, dtype=np.float64)
        where = self.meta.get("source", "curve")
        if t.ndim != 1 or t.shape != f.shape or t.size < 2:
            raise ConfigError(
                f"{where}: time and force must be 1-D of equal length >= 2 (got {t.shape}, {f.shape})"
            )
        for name, arr in (("time", t), ("force", f)):
            bad = ~np.isfinite(arr)
            if np.any(bad):
                raise ConfigError(
                    f"{where}: {name} has {int(bad.sum())} non-finite value(s), first at sample "
                    f"{int(np.argmax(bad))}; drop them explicitly (drop_invalid=True) if intended"
                )
        steps = np.diff(t)
        if np.any(steps <= 0):
            i = int(np.argmax(steps <= 0))
            raise ConfigError(
                f"{where}: time must be strictly increasing; sample {i + 1} (t = {t[i + 1]:.6g} s) "
                f"follows t = {t[i]:.6g} s"
            )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "force", f)

    @property
    def dt(self) -> float:
        """Median sampling interval [s]."""
        return float(np.median(np.diff(self.t)))

    @property
    def peak(self) -> float:
        return float(np.max(self.force))

    def replace(self, **changes) -> "ReferenceCurve":
        """A new curve with some fields changed; `meta` entries are merged, not replaced."""
        meta = {**self.meta, **changes.pop("meta", {})}
        return dataclasses.replace(self, meta=meta, **changes)

    def check_ends(self, tolerance: float = 0.05) -> None:
        """Warn when the curve does not start and end near 0 N (within `tolerance` x peak)."""
        scale = max(abs(self.peak), 1e-300)
        for name, value in (("starts", self.force[0]), ("ends", self.force[-1])):
            if abs(value) > tolerance * scale:
                warnings.warn(
                    f"{self.meta.get('source', 'curve')}: {name} at {value:.4g} N, "
                    f"{abs(value) / scale:.0%} of the peak (expected near 0 N: truncated or "
                    "offset curve?)",
                    CurveWarning,
                    stacklevel=2,
                )
