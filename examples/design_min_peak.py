"""Design study: where to put the motors, and how to split their mass, to lower the peak force.

The question drone makers ask: for a given impact velocity, which arrangement of the
non-fragmenting parts (motor positions and masses) and which shell burst load give the
lowest peak contact force, at the same total mass? This example takes the substitute
structure (examples/substitute_k6.toml: 120 mm PLA shell and two 42.3 g motors in line)
on the rigid target at 107.4 m/s and lets dsm-jax search, by gradient descent through the
solver, over

- the start of each motor window (motor 1 in 5-30 mm, motor 2 in 54-96 mm from the nose,
  so that the 24 mm windows never overlap and stay inside the shell),
- each motor's mass (20-65 g) with the total mass held at the initial 95.3 g,
- the shell burst-load scale, from 0.5 up to the value at which the lower limit velocity
  `v_ls` (which grows as its square root) reaches the impact velocity: a stronger shell
  would take the impact outside the DSM's validity range.

The objective is a smooth maximum (log-sum-exp at 1 % of the initial peak) of the force
curve; the peaks printed are the true maxima on the output grid. Runs in well under a
minute on a laptop CPU:

    python examples/design_min_peak.py
"""

from pathlib import Path

import dsm_jax

HERE = Path(__file__).resolve().parent

scenario = dsm_jax.load_config(HERE / "substitute_k6.toml")
velocity = 107.4  # m/s
v_ls = float(scenario.model.projectile.lower_limit_velocity)
bounds = {
    "position[motor 1]": (0.005, 0.030),  # m, window start
    "position[motor 2]": (0.054, 0.096),
    "mass[motor 1]": (0.020, 0.065),  # kg
    "mass[motor 2]": (0.020, 0.065),
    "burst_scale": (0.5, 0.999 * (velocity / v_ls) ** 2),  # keeps v_ls below v_i
}
result = dsm_jax.minimise_peak_force(scenario, velocity, list(bounds), bounds, steps=60, learning_rate=0.05)

print(f"{'input':>18} {'initial':>10} {'design':>10}  unit")
for name, values in result.as_dict()["inputs"].items():
    print(f"{name:>18} {values['initial']:10.4g} {values['design']:10.4g}  {values['unit']}")
print(
    f"peak force: {result.initial_peak_N / 1e3:.2f} kN -> {result.peak_N / 1e3:.2f} kN "
    f"({result.peak_N / result.initial_peak_N - 1:+.1%})"
)
print(f"total mass: {result.initial_mass_kg * 1e3:.2f} g -> {result.total_mass_kg * 1e3:.2f} g")
print(f"design valid at {velocity} m/s: {result.classification.valid}")
