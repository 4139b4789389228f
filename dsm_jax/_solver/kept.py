"""Traced programs kept between processes, so that a warm start neither traces nor compiles.

JAX's persistent compilation cache (dsm_jax/_precision.py) saves the XLA compile, but every
new process still traces and lowers a program before it can look the compile up: 2 s of a
substitute-structure `simulate` and 14 s of the forward-mode sensitivity study on 2 cores.
[`keep`][] saves the traced program as well. The first process exports it (`jax.export`:
StableHLO, serialised with flatbuffers) into [`programs_dir`][]; later processes load it and
call it, and its compile is then a hit of the compilation cache.

A program is found again only under the same key: its `name` (which must say everything
the function closes over), the static parts of the arguments (equinox's static fields and
non-array values), the shape, dtype and weak type of every array argument, the dsm-jax
source, the versions of the libraries that trace it, float64 and the device. A static part
whose text holds an object's address (`at 0x`) differs in every process and is never kept.
An unreadable file is exported anew; the programs of old environments are removed. A kept
program has no derivative rule (it is exported without one): keep only programs that are
called, never transformed from outside.
"""

import functools
import hashlib
import importlib.metadata
import os
import pickle
import shutil
import tempfile
from pathlib import Path

import equinox as eqx
import jax
import numpy as np

from .._precision import programs_dir

#: How many environments (dsm-jax source and library versions) keep their programs: those
#: written longest ago are removed when a new one writes its first program.
ENVIRONMENTS = 3
#: Why a traced program cannot be written: flatbuffers missing (ImportError), an output
#: that pickle cannot write.
_NOT_SERIALISABLE = (ImportError, TypeError, AttributeError, pickle.PicklingError)
#: The libraries whose versions are part of a kept program's key.
_LIBRARIES = ("jax", "jaxlib", "equinox", "diffrax", "lineax", "numpy", "flatbuffers")


@functools.cache
def _environment() -> str:
    """What every key holds: the dsm-jax source, library versions, float64 and the device."""
    package = Path(__file__).resolve().parents[1]
    source = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        source.update(path.relative_to(package).as_posix().encode())
        source.update(path.read_bytes())
    versions = []
    for name in _LIBRARIES:
        try:
            versions.append(f"{name}={importlib.metadata.version(name)}")
        except importlib.metadata.PackageNotFoundError:
            versions.append(f"{name}=absent")
    device = jax.devices()[0]
    return "|".join(
        [
            source.hexdigest(),
            *versions,
            f"x64={jax.config.jax_enable_x64}",
            device.platform,
            device.device_kind,
            f"EQX_ON_ERROR={os.environ.get('EQX_ON_ERROR', '')}",
        ]
    )


def _path(folder: Path, name: str, treedef, static, avals) -> Path | None:
    """Where a program is kept, or None when its static parts differ in every process.

    `folder/<environment>/<key>.program`: one subfolder per dsm-jax source and library set.
    """
    static_leaves, static_def = jax.tree.flatten(static)
    text = repr((name, str(treedef), str(static_def), static_leaves, avals))
    if " at 0x" in text:
        return None
    environment = hashlib.sha256(_environment().encode()).hexdigest()[:32]
    return folder / environment / (hashlib.sha256(text.encode()).hexdigest() + ".program")


def _prune(folder: Path) -> None:
    """Remove the programs of all but the [`ENVIRONMENTS`][] most recently written environments."""
    try:
        others = sorted((p for p in folder.iterdir() if p.is_dir()), key=lambda p: p.stat().st_mtime)
        for old in others[:-ENVIRONMENTS]:
            shutil.rmtree(old, ignore_errors=True)
    except OSError:
        pass


def _load(path: Path):
    """`(exported, output placeholders, output static parts)` from `path`, or None."""
    try:
        blob, placeholders, out_static = pickle.loads(path.read_bytes())
        return jax.export.deserialize(bytearray(blob)), placeholders, out_static
    except (OSError, EOFError, ValueError, TypeError, AttributeError, ImportError, pickle.UnpicklingError):
        return None


def _export(fn, treedef, static, avals, path: Path):
    """Trace and export `fn` for these arguments, write it to `path`; None if it cannot be kept."""
    outputs = {}

    def flat(*leaves):
        args, kwargs = eqx.combine(jax.tree.unflatten(treedef, leaves), static)
        out_dynamic, out_static = eqx.partition(fn(*args, **kwargs), eqx.is_array)
        outputs["parts"] = (jax.tree.map(lambda _: np.empty(0), out_dynamic), out_static)
        return jax.tree.leaves(out_dynamic)

    shapes = [jax.ShapeDtypeStruct(a.shape, a.dtype, weak_type=a.weak_type) for a in avals]
    exported = jax.export.export(jax.jit(flat))(*shapes)
    try:
        blob = pickle.dumps((bytes(exported.serialize()), *outputs["parts"]))
    except _NOT_SERIALISABLE:
        return None
    try:
        if not path.parent.exists():
            path.parent.mkdir(mode=0o700, parents=True)
            _prune(path.parent.parent)
        with tempfile.NamedTemporaryFile(dir=path.parent, suffix=".partial", delete=False) as tmp:
            try:
                tmp.write(blob)
            except OSError:
                tmp.close()
                os.unlink(tmp.name)
                raise
        os.replace(tmp.name, path)  # whole or not at all: a reader never sees half a file
    except OSError:
        pass  # a read-only or full cache folder: the program is still used in this process
    return exported, *outputs["parts"]


def keep(fn, name: str):
    """`fn`, to be traced inside a `jit`, running a program kept on disk when there is one.

    `name` identifies `fn` and every value it closes over (e.g. `"simulate/batched=True/uniform=True/curves=False"`).
    Without a programs folder (`DSM_JAX_CACHE_DIR=off`), or for arguments that cannot be
    keyed, `fn` is traced as usual.
    """

    def kept(*args, **kwargs):
        folder = programs_dir()
        dynamic, static = eqx.partition((args, kwargs), eqx.is_array)
        leaves, treedef = jax.tree.flatten(dynamic)
        avals = [jax.typeof(x) for x in leaves]
        described = [(a.shape, str(a.dtype), a.weak_type) for a in avals]
        path = None if folder is None else _path(folder, name, treedef, static, described)
        if path is None:
            return fn(*args, **kwargs)
        program = _load(path) or _export(fn, treedef, static, avals, path)
        if program is None:
            return fn(*args, **kwargs)
        exported, placeholders, out_static = program
        out = jax.tree.unflatten(jax.tree.structure(placeholders), exported.call(*leaves))
        return eqx.combine(out, out_static)

    return kept
