"""XLA compiler options for dsm-jax's compiled programs.

On the CPU, jaxlib 0.10 hands elementwise fusions to YNNPACK by default. For the DSM's
output stage (a few smoothed switches and half-sines on every output time of every curve)
that is the slower path: a batch of 1,000 substitute-structure curves on 2,001 points took
140 us a curve without it and 240 us with it, in one process (benchmarks/README.md). The
option is set per program, through `jax.jit(..., compiler_options=...)`, never for the
whole process, and only where the installed jaxlib knows it.

The options are part of the key of JAX's persistent compilation cache (dsm_jax/_precision.py),
serialised in a fixed order, so a program jitted with them is found again by the next
process (tests/test_cache.py); the probe below is one such tiny cached program.
"""

import functools

import equinox as eqx
import jax

from .kept import keep

_CANDIDATES = {"xla_cpu_experimental_ynn_fusion_type": ""}


@functools.cache
def compiler_options() -> dict:
    """Options for `jax.jit(..., compiler_options=...)` of a DSM program (empty if unknown).

    Pass them when jitting [`solve`][dsm_jax.solve] yourself; dsm-jax's own programs already use them.
    """
    try:
        jax.jit(lambda x: x + 1.0, compiler_options=_CANDIDATES).lower(0.0).compile()
    except RuntimeError:  # an older jaxlib: "No such compile option"
        return {}
    return dict(_CANDIDATES)


def jit(fn, **kwargs):
    """`jax.jit` with [`compiler_options`][]."""
    return jax.jit(fn, compiler_options=compiler_options(), **kwargs)


def filter_jit(fn, *, kept: str | None = None):
    """`equinox.filter_jit` with [`compiler_options`][].

    `kept`: the name under which the traced program is kept between processes
    ([`keep`][dsm_jax._solver.kept.keep]); it must say everything `fn` closes over.
    """
    return eqx.filter_jit(fn if kept is None else keep(fn, kept), compiler_options=compiler_options())
