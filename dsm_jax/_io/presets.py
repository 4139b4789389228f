"""The shipped presets (dsm_jax/presets/*.toml), listed and read once, without JAX.

Used by [`preset`][dsm_jax.preset] and `preset_names` (which build scenarios) and by
`dsm-jax presets` (which only prints the files' velocities and descriptions).
"""

import difflib
import tomllib
from importlib import resources

from .._errors import ConfigError


def _folder():
    return resources.files("dsm_jax").joinpath("presets")


def preset_names() -> list[str]:
    """Names of the shipped presets (the paper's cases)."""
    return sorted(f.name.removesuffix(".toml") for f in _folder().iterdir() if f.name.endswith(".toml"))


def preset_data(name: str) -> dict:
    """The parsed TOML of the shipped preset `name`.

    **Raises:** `ConfigError` naming an unknown preset, the available ones and the closest name.
    """
    names = preset_names()
    if name not in names:
        close = difflib.get_close_matches(name, names, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ConfigError(f"preset = {name!r}: unknown (available: {', '.join(names)}){hint}")
    return tomllib.loads(_folder().joinpath(f"{name}.toml").read_text(encoding="utf-8"))
