"""The one batching loop: a `vmap`ped function applied chunk by chunk, the last chunk padded.

Every chunk has the same shape, so one compiled program serves any batch size, and memory
stays bounded by the chunk. Used by [`simulate`][dsm_jax.simulate] (velocities),
[`evaluate_cases`][] (sweep cases, sharded over devices, with a progress bar) and the local
sensitivities (velocities and input values).
"""

import jax
import jax.numpy as jnp
import numpy as np

#: Curves per compiled call of a batch of force curves ([`force_solver`][dsm_jax.force_solver],
#: [`simulate`][dsm_jax.simulate]) on a CPU, by `model.solver`. A chunk whose working arrays
#: stay in the processor's cache runs faster per curve than a long one: on the 2-core VM of
#: benchmarks/README.md (2 MiB L2 a core, 32 MiB L3), 2,001 output points, the substitute
#: structure took 102-113 us a curve in chunks of 64-128 against 153-174 us in chunks of 1,024
#: (Dopri5; on the plate 219-244 against 304-307 us), the quadrature 35-48 us in chunks of
#: 128-256 against 50-60 us. Other devices keep [`DEVICE_CHUNK`][].
CPU_CHUNKS = {"dopri5": 64, "quadrature": 128}
#: Curves per compiled call on an accelerator, which needs wide batches to fill.
DEVICE_CHUNK = 1024


def curve_chunk(model) -> int:
    """The default chunk of a batch of force curves of `model` on the default device."""
    if jax.default_backend() == "cpu":
        return CPU_CHUNKS[model.solver]
    return DEVICE_CHUNK


def in_chunks(fn, xs, chunk: int, *, ragged: bool = True, sharding=None, host: bool = False, on_chunk=None):
    """`fn` (vmapped over the leading axis) applied to `xs` chunk by chunk.

    - `xs`: an array or a pytree of arrays sharing their leading (case) axis of size `n`;
      `fn` gets one chunk of the same structure (NumPy arrays are sliced as NumPy arrays).
    - `chunk`: cases per call; the last chunk is padded by repeating the last case and the
      padding is cut from the result.
    - `ragged`: a batch of at most `chunk` cases is passed as is (one call, no padding);
      `False` pads it to `chunk` too (so that one program serves every small batch).
    - `sharding`: where to place each chunk (`jax.device_put`) before the call, or `None`.
    - `host`: copy each chunk's result to NumPy once the next chunk is dispatched (the
      device keeps busy, device memory stays bounded) and return NumPy arrays.
    - `on_chunk`: called with the number of real (unpadded) cases of each finished chunk.
    """
    xs = jax.tree.map(lambda x: x if isinstance(x, np.ndarray) else jnp.asarray(x), xs)
    n = jax.tree.leaves(xs)[0].shape[0]
    if ragged and n <= chunk:
        chunk = n
    pad = (-n) % chunk

    def padded(x):  # NumPy inputs stay NumPy: slicing them dispatches nothing
        lib = np if isinstance(x, np.ndarray) else jnp
        return lib.concatenate([x, lib.repeat(x[-1:], pad, axis=0)])

    if pad:
        xs = jax.tree.map(padded, xs)
    concatenate = np.concatenate if host else jnp.concatenate
    parts = []
    pending = None
    done = 0

    def finish(out):
        nonlocal done
        parts.append(jax.tree.map(np.asarray, out) if host else out)
        if on_chunk is not None:
            on_chunk(min(chunk, n - done))
        done += min(chunk, n - done)

    for start in range(0, n + pad, chunk):
        block = jax.tree.map(lambda x, s=start: x[s : s + chunk], xs)
        if sharding is not None:
            block = jax.device_put(block, sharding)
        out = fn(block)
        if pending is not None:
            finish(pending)
        pending = out
    finish(pending)
    if len(parts) == 1 and not pad and not host:  # (host: writable copies, as np.concatenate gives)
        return parts[0]
    return jax.tree.map(lambda *ps: concatenate(ps)[:n], *parts)


def replace_rows(tree, rows, new):
    """`tree` (arrays sharing a leading case axis) with the cases where the mask `rows` holds
    replaced by those of `new`, in order (NumPy arrays)."""
    index = np.flatnonzero(rows)

    def put(a, b):
        out = np.array(a)
        out[index] = np.asarray(b)
        return out

    return jax.tree.map(put, tree, new)
