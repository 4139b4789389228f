"""JAX as dsm-jax needs it, set at the first JAX use: float64 and the persistent compilation cache.

Imported by every subpackage whose modules run JAX code (`_physics`, `_solver`, `_analysis`,
`_curves`), so that both settings are in place before any of them does: `dsm_jax.simulate(...)`
and `from dsm_jax._solver.solve import solve` alike. `import dsm_jax` alone does not import JAX
(the CLI's `--help` stays fast); when JAX is already imported, it configures JAX at once.

- float64 (`jax_enable_x64`) unless `DSM_JAX_ENABLE_X64=0`.
- JAX's persistent compilation cache, so that a program is compiled once per machine rather
  than once per process: in [`cache_dir`][] (the user's cache folder, `DSM_JAX_CACHE_DIR` to
  move it, `DSM_JAX_CACHE_DIR=off` to leave it off), every program cached however small or
  quick to compile. A cache folder the user already gave JAX (`JAX_COMPILATION_CACHE_DIR` or
  `jax.config`) is left as it is unless `DSM_JAX_CACHE_DIR` is set.
- dsm-jax's traced programs, kept in the same folder so that a warm process does not trace
  them again ([`programs_dir`][], dsm_jax/_solver/kept.py).
"""

import os
import sys
import warnings
from pathlib import Path

#: Values of `DSM_JAX_CACHE_DIR` that turn dsm-jax's compilation cache off (any case).
CACHE_OFF = ("off", "0", "false", "no", "none")


def enable_x64() -> None:
    """Turn on `jax_enable_x64` unless the environment says `DSM_JAX_ENABLE_X64=0`."""
    if os.environ.get("DSM_JAX_ENABLE_X64", "1") != "0":
        import jax

        jax.config.update("jax_enable_x64", True)


def default_cache_dir() -> Path:
    """The user's cache folder for dsm-jax's compiled programs, by the platform's convention.

    Linux and other Unix: `$XDG_CACHE_HOME/dsm-jax/jax` (`~/.cache/dsm-jax/jax` when unset);
    macOS: `~/Library/Caches/dsm-jax/jax`; Windows: `%LOCALAPPDATA%\\dsm-jax\\Cache\\jax`.
    """
    if sys.platform == "win32":
        base = os.environ.get("LOCALAPPDATA") or str(Path.home() / "AppData" / "Local")
        return Path(base) / "dsm-jax" / "Cache" / "jax"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "dsm-jax" / "jax"
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    base = Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache"
    return base / "dsm-jax" / "jax"


def cache_dir() -> Path | None:
    """The compilation cache folder `DSM_JAX_CACHE_DIR` asks for, or None when it says off.

    Unset or empty: [`default_cache_dir`][]; one of `off`, `0`, `false`, `no`, `none`: None;
    otherwise the path it names (`~` expanded).
    """
    value = os.environ.get("DSM_JAX_CACHE_DIR", "").strip()
    if not value:
        return default_cache_dir()
    if value.lower() in CACHE_OFF:
        return None
    return Path(value).expanduser()


def programs_dir() -> Path | None:
    """The folder of dsm-jax's kept traced programs (`programs` in [`cache_dir`][]), or None when off.

    JAX's own cache files sit beside it (JAX reads only `*-cache` files of the folder).
    """
    folder = cache_dir()
    return None if folder is None else folder / "programs"


def enable_cache(path=None) -> Path | None:
    """Turn on JAX's persistent compilation cache in `path` (default [`cache_dir`][]).

    Every program is written, however small (`jax_persistent_cache_min_entry_size_bytes`
    -1) or quick to compile (`jax_persistent_cache_min_compile_time_secs` 0): dsm-jax's CLI
    runs many programs of well under a second each. Returns the folder in use, or None when
    the cache stays off: `DSM_JAX_CACHE_DIR=off`, or a folder that cannot be created (a
    warning says so). Without `path` and `DSM_JAX_CACHE_DIR`, a folder already given to JAX
    is kept.
    """
    import jax
    from jax.experimental.compilation_cache import compilation_cache

    current = jax.config.jax_compilation_cache_dir
    if path is None:
        if current and not os.environ.get("DSM_JAX_CACHE_DIR", "").strip():
            return Path(current)
        path = cache_dir()
        if path is None:
            return None
    path = Path(path).expanduser().absolute()
    try:
        # Only this user may write it: JAX runs what it loads from the cache.
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError as err:
        warnings.warn(
            f"DSM_JAX_CACHE_DIR: the compilation cache folder {str(path)!r} cannot be created ({err}); "
            "programs are compiled in every process",
            stacklevel=2,
        )
        return None
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)
    if current != str(path):
        jax.config.update("jax_compilation_cache_dir", str(path))
        # JAX decides once per process, at its first compile, whether a cache is in use:
        # let it decide again when it compiled before without this folder.
        compilation_cache.reset_cache()
    return path


enable_x64()
enable_cache()
