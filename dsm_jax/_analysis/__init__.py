from .. import _precision  # noqa: F401  (float64 before any JAX code of this subpackage runs)
