"""`dsm-jax presets`: the shipped presets, read as TOML (no JAX: nothing is built or solved)."""

import tomllib
from importlib import resources


def listing() -> list[tuple[str, float, str]]:
    """`(name, velocity [m/s], description)` of each shipped preset, by name."""
    from .._io.units import to_si

    files = {
        f.name.removesuffix(".toml"): f for f in resources.files("dsm_jax").joinpath("presets").iterdir()
    }
    rows = []
    for name in sorted(n for n, f in files.items() if f.name.endswith(".toml")):
        entry = files[name]
        data = tomllib.loads(entry.read_text(encoding="utf-8"))
        velocity = to_si(f"preset {name}: impact.velocity", data["impact"]["velocity"], "velocity")
        default = data.get("projectile", {}).get("name", "projectile")
        rows.append((name, velocity, data.get("about", {}).get("description", default)))
    return rows


def run(args) -> int:
    for name, velocity, description in listing():
        print(f"{name:24s} {velocity:7.4g} m/s  {description}")
    return 0
