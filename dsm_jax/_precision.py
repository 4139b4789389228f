"""float64 in JAX (`jax_enable_x64`) for dsm-jax's code, unless `DSM_JAX_ENABLE_X64=0`.

Imported by every subpackage whose modules run JAX code (`_physics`, `_solver`, `_analysis`,
`_curves`), so that float64 is on before any of them does: `dsm_jax.simulate(...)` and
`from dsm_jax._solver.solve import solve` alike. `import dsm_jax` alone does not import JAX
(the CLI's `--help` stays fast); when JAX is already imported, it turns float64 on at once.
"""

import os


def enable_x64() -> None:
    """Turn on `jax_enable_x64` unless the environment says `DSM_JAX_ENABLE_X64=0`."""
    if os.environ.get("DSM_JAX_ENABLE_X64", "1") != "0":
        import jax

        jax.config.update("jax_enable_x64", True)


enable_x64()
