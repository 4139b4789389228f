"""dsm-jax: the differentiable drone strike model (DSM).

Predicts the contact force-time curve of a small drone striking a metallic aircraft
structure: the Riera aircraft impact model for the fragmenting parts superposed with a
1-DoF spring-mass pulse per non-fragmenting part. The specification is MODEL.md.

Importing dsm_jax enables float64 in JAX (`jax_enable_x64`), which the default tolerances
need; set `DSM_JAX_ENABLE_X64=0` before importing to keep JAX's float32 default and use
[`astype`][] with `jnp.float32` (the float32 path).
"""

import os

import jax

if os.environ.get("DSM_JAX_ENABLE_X64", "1") != "0":
    jax.config.update("jax_enable_x64", True)

from ._analysis.calibration.fit import CalibrationResult, calibrate  # noqa: E402
from ._analysis.design import DesignResult, minimise_peak_force  # noqa: E402
from ._analysis.global_sensitivity import (  # noqa: E402
    GlobalSensitivity,
    Normal,
    SampleSizeWarning,
    SobolIndices,
    Uniform,
    global_sensitivity,
    saltelli_sample,
    sobol_indices,
)
from ._analysis.sensitivity import LocalSensitivity, local_sensitivity, velocity_sensitivity  # noqa: E402
from ._analysis.sweep import classify_cases, evaluate_cases, study_grid  # noqa: E402
from ._curves.curve import ReferenceCurve  # noqa: E402
from ._curves.filters import (  # noqa: E402
    butterworth_filter,
    butterworth_filter_info,
    butterworth_filter_jax,
    cfc_filter,
    cfc_filter_info,
    cfc_filter_jax,
)
from ._curves.metrics import compare_curves, find_peaks, impulse, match_peaks, r_squared  # noqa: E402
from ._curves.preprocess import align_at_contact, check_curve, filter_curve, remove_baseline, resample  # noqa: E402
from ._curves.readers import read_curve  # noqa: E402
from ._errors import ConfigError, CurveWarning, DurationWarning, SolveError, ValidityWarning  # noqa: E402
from ._io.calibration_study import Study, load_study  # noqa: E402
from ._io.config import load_config, preset, preset_names, scenario_from_dict  # noqa: E402
from ._io.sensitivity_study import SensitivityStudy, load_sensitivity_study, run_sensitivity_study  # noqa: E402
from ._io.sweep_study import SweepStudy, load_sweep, merge_tables, run_sweep, sweep_from_dict  # noqa: E402
from ._physics.classify import (  # noqa: E402
    Classification,
    ClassificationInputs,
    ballistic_limit,
    classify,
    koechlin_potapov,
)
from ._physics.model import DroneStrikeModel  # noqa: E402
from ._physics.projectile import (  # noqa: E402
    Component,
    Distribution,
    Projectile,
    Segment,
    burst_load_from_yield,
    make_projectile,
)
from ._physics.smooth import smooth_step  # noqa: E402
from ._physics.spring_mass import one_dof_force, two_dof_hertz  # noqa: E402
from ._physics.target import DeformableTarget, RigidTarget  # noqa: E402
from ._plot.sensitivity import plot_tornado, plot_velocity_sensitivity  # noqa: E402
from ._plot.sweep import plot_envelope, plot_heatmap  # noqa: E402
from ._solver.compile import compiler_options  # noqa: E402
from ._solver.simulate import Prediction, Scenario, astype, estimate_duration, simulate, time_grid  # noqa: E402
from ._solver.solve import ImpactSolution, force_solver, solve  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "CalibrationResult",
    "Classification",
    "ClassificationInputs",
    "Component",
    "ConfigError",
    "CurveWarning",
    "DeformableTarget",
    "DesignResult",
    "Distribution",
    "DroneStrikeModel",
    "DurationWarning",
    "GlobalSensitivity",
    "ImpactSolution",
    "LocalSensitivity",
    "Normal",
    "Prediction",
    "Projectile",
    "ReferenceCurve",
    "RigidTarget",
    "SampleSizeWarning",
    "Scenario",
    "Segment",
    "SensitivityStudy",
    "SobolIndices",
    "SolveError",
    "Study",
    "SweepStudy",
    "Uniform",
    "ValidityWarning",
    "align_at_contact",
    "astype",
    "ballistic_limit",
    "burst_load_from_yield",
    "butterworth_filter",
    "butterworth_filter_info",
    "butterworth_filter_jax",
    "calibrate",
    "cfc_filter",
    "cfc_filter_info",
    "cfc_filter_jax",
    "check_curve",
    "classify",
    "classify_cases",
    "compare_curves",
    "compiler_options",
    "estimate_duration",
    "evaluate_cases",
    "filter_curve",
    "find_peaks",
    "force_solver",
    "global_sensitivity",
    "impulse",
    "koechlin_potapov",
    "load_config",
    "load_sensitivity_study",
    "load_study",
    "load_sweep",
    "local_sensitivity",
    "make_projectile",
    "match_peaks",
    "merge_tables",
    "minimise_peak_force",
    "one_dof_force",
    "plot_envelope",
    "plot_heatmap",
    "plot_tornado",
    "plot_velocity_sensitivity",
    "preset",
    "preset_names",
    "r_squared",
    "read_curve",
    "remove_baseline",
    "resample",
    "run_sensitivity_study",
    "run_sweep",
    "saltelli_sample",
    "scenario_from_dict",
    "simulate",
    "smooth_step",
    "sobol_indices",
    "solve",
    "study_grid",
    "sweep_from_dict",
    "time_grid",
    "two_dof_hertz",
    "velocity_sensitivity",
]
