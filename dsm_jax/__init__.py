"""dsm-jax: the differentiable drone strike model (DSM).

Predicts the contact force-time curve of a small drone striking a metallic aircraft
structure: the Riera aircraft impact model for the fragmenting parts superposed with a
1-DoF spring-mass pulse per non-fragmenting part. The specification is MODEL.md.

The public names below are imported on first use (`dsm_jax.simulate` imports the solver
then), so `import dsm_jax` and `dsm-jax --help` do not pay for JAX.

dsm-jax runs JAX in float64 (`jax_enable_x64`), which the default tolerances need: it is
turned on before any of dsm-jax's JAX code runs (at once if JAX is already imported). Set
`DSM_JAX_ENABLE_X64=0` before importing to keep JAX's float32 default and use
[`astype`][] with `jnp.float32` (the float32 path).
"""

import importlib
import sys

# The public API by role: the module each name lives in.
_EXPORTS = {
    # errors and warnings
    "._errors": ("ConfigError", "CurveWarning", "DurationWarning", "SolveError", "ValidityWarning"),
    # the physical model
    "._physics.projectile": (
        "Component",
        "Distribution",
        "Projectile",
        "Segment",
        "burst_load_from_yield",
        "make_projectile",
    ),
    "._physics.target": ("DeformableTarget", "RigidTarget"),
    "._physics.model": ("DroneStrikeModel",),
    "._physics.smooth": ("smooth_step",),
    "._physics.spring_mass": ("one_dof_force", "two_dof_hertz"),
    "._physics.classify": (
        "Classification",
        "ClassificationInputs",
        "ballistic_limit",
        "classify",
        "koechlin_potapov",
    ),
    # solving
    "._solver.solve": ("ImpactSolution", "force_solver", "solve"),
    "._solver.simulate": ("Prediction", "Scenario", "astype", "estimate_duration", "simulate", "time_grid"),
    "._solver.compile": ("compiler_options",),
    # input files and presets
    "._io.config": ("load_config", "preset", "preset_names", "scenario_from_dict"),
    # analyses and their study files
    "._analysis.sweep": ("classify_cases", "evaluate_cases", "study_grid"),
    "._io.sweep_study": ("SweepStudy", "load_sweep", "merge_tables", "run_sweep", "sweep_from_dict"),
    "._analysis.sensitivity": ("LocalSensitivity", "local_sensitivity", "velocity_sensitivity"),
    "._analysis.global_sensitivity": (
        "GlobalSensitivity",
        "Normal",
        "SampleSizeWarning",
        "SobolIndices",
        "Uniform",
        "global_sensitivity",
        "saltelli_sample",
        "sobol_indices",
    ),
    "._io.sensitivity_study": ("SensitivityStudy", "load_sensitivity_study", "run_sensitivity_study"),
    "._analysis.design": ("DesignResult", "minimise_peak_force"),
    "._analysis.calibration.fit": ("CalibrationResult", "calibrate"),
    "._io.calibration_study": ("Study", "load_study"),
    # reference curves
    "._curves.curve": ("ReferenceCurve",),
    "._curves.readers": ("read_curve",),
    "._curves.preprocess": ("align_at_contact", "check_curve", "filter_curve", "remove_baseline", "resample"),
    "._curves.filters": (
        "butterworth_filter",
        "butterworth_filter_info",
        "butterworth_filter_jax",
        "cfc_filter",
        "cfc_filter_info",
        "cfc_filter_jax",
    ),
    "._curves.metrics": ("compare_curves", "find_peaks", "impulse", "match_peaks", "r_squared"),
    # figures
    "._plot.sweep": ("plot_envelope", "plot_heatmap"),
    "._plot.sensitivity": ("plot_tornado", "plot_velocity_sensitivity"),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_MODULE_OF)


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("dsm-jax")
    except metadata.PackageNotFoundError:  # running from a source tree that is not installed
        return "0+unknown"


def __getattr__(name: str):
    if name == "__version__":
        value = _version()
    elif name in _MODULE_OF:
        value = getattr(importlib.import_module(_MODULE_OF[name], __name__), name)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value  # once imported, an ordinary attribute
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__, "__version__"})


if "jax" in sys.modules:  # JAX already imported: float64 now, as before any dsm-jax JAX code
    from . import _precision  # noqa: F401
