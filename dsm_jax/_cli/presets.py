"""`dsm-jax presets`: the shipped presets, read as TOML (no JAX: nothing is built or solved)."""

from .._io.presets import preset_data, preset_names


def listing() -> list[tuple[str, float, str]]:
    """`(name, velocity [m/s], description)` of each shipped preset, by name."""
    from .._io.units import to_si

    rows = []
    for name in preset_names():
        data = preset_data(name)
        velocity = to_si(f"preset {name}: impact.velocity", data["impact"]["velocity"], "velocity")
        default = data.get("projectile", {}).get("name", "projectile")
        rows.append((name, velocity, data.get("about", {}).get("description", default)))
    return rows


def run(args) -> int:
    for name, velocity, description in listing():
        print(f"{name:24s} {velocity:7.4g} m/s  {description}")
    return 0
