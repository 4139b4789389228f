"""Independent reference implementations that check dsm_jax; not part of the installed package.

- `sharp`: the sharp, event-based DSM of MODEL.md (scipy `solve_ivp`, no smoothing), the
  ground truth of the tests and the baseline of the benchmarks.
- `virtual_test`: the 1-D discrete multi-body impact model that generates the shipped
  virtual-test curves in `reference_curves/` (not the DSM).

Import them from the repository root (`python -m pytest` and `python -m benchmarks.X` put it
on the path).
"""
