"""Continuous inputs of a scenario addressed by name (sweeps, sensitivities, calibration).

An input name is a quantity, optionally with a component in brackets:

- `velocity` (`v_i` [m/s]); `gamma`, `xi` (target inclination [rad]);
- `m_t` [kg], `k_t` [N/m], `c_t` [N s/m] (deformable target);
- `k_e` [N/m], `t_f` [s] (every component, or one: `k_e[motor 1]`); `stiffness` is `k_e`
  by the name of the input files (`k_el` of an elastic-plastic component);
- `yield_force` [N], `hardening` [N/m], `unloading_stiffness` [N/m], `hardening_exponent`
  (elastic-plastic components: all of them, or one); `stack_hardening` (MODEL.md 9.2);
- `mass[motor 1]` [kg], `position[motor 1]` (window start [m]; the window keeps its length);
- `x_plas` [m], `burst_scale`, `mass_scale` (multiply `P_c(s)`, `mu(s)`).

[`resolve`][] checks a name against a model before anything is traced; [`apply`][] puts
values in with `eqx.tree_at` (traceable, so it works under `vmap`, `grad` and `jit`);
[`check_values`][] checks concrete values (sign, range, window inside the projectile).
"""

import dataclasses
import difflib
import re

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._errors import ConfigError
from .._physics.model import DroneStrikeModel
from .._quantities import CONTACT_LAW_OF, PER_COMPONENT, QUANTITIES

_NEED_COMPONENT = ("mass", "position")
_TARGET = ("m_t", "k_t", "c_t")
_NAME = re.compile(r"^\s*([a-z_]+)\s*(?:\[\s*(.+?)\s*\])?\s*$")


@dataclasses.dataclass(frozen=True)
class Input:
    """A resolved input: `quantity` (a key of `QUANTITIES`), optionally one `component`."""

    name: str
    quantity: str
    component: str | None = None
    index: int | None = None

    @property
    def kind(self) -> str:
        return QUANTITIES[self.quantity].kind

    @property
    def unit(self) -> str:
        """SI unit of the values passed to [`apply`][]."""
        return QUANTITIES[self.quantity].unit

    @property
    def column(self) -> str:
        """Column name with its unit, e.g. `velocity_m_s`, `gamma_deg`, `k_e_motor_1_N_m`."""
        base = self.quantity if self.component is None else f"{self.quantity}_{self.component}"
        base = re.sub(r"\W+", "_", base).strip("_")
        suffix = QUANTITIES[self.quantity].column_suffix
        return f"{base}_{suffix}" if suffix else base

    @property
    def column_factor(self) -> float:
        """Factor from the SI value to the column's unit (rad -> deg)."""
        return QUANTITIES[self.quantity].column_factor


def input_names() -> tuple[str, ...]:
    """The quantities that can be addressed (see the module docstring)."""
    return tuple(QUANTITIES)


def resolve(name: str, model: DroneStrikeModel, field: str = "input") -> Input:
    """Check `name` against `model` and return the [`Input`][] it addresses."""
    match = _NAME.match(name) if isinstance(name, str) else None
    quantity, component = (match.group(1), match.group(2)) if match else (None, None)
    if quantity not in QUANTITIES:
        close = difflib.get_close_matches(str(quantity or name), QUANTITIES, n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise ConfigError(
            f"{field} = {name!r}: unknown input{hint}; known inputs: {', '.join(QUANTITIES)} "
            "(k_e, t_f, mass, position may name a component: 'mass[motor 1]')"
        )
    names = model.projectile.components.names
    if component is not None:
        if quantity not in PER_COMPONENT:
            raise ConfigError(f"{field} = {name!r}: {quantity} does not belong to a component")
        if component not in names:
            raise ConfigError(f"{field} = {name!r}: no component {component!r} (components: {list(names)})")
        index = names.index(component)
        law = model.projectile.components.contact[index]
        if quantity in CONTACT_LAW_OF and law != CONTACT_LAW_OF[quantity]:
            raise ConfigError(
                f"{field} = {name!r}: component {component!r} has contact = {law!r}; "
                f"{quantity} belongs to the {CONTACT_LAW_OF[quantity]!r} law"
            )
        return Input(name, quantity, component, index)
    if quantity in _NEED_COMPONENT:
        raise ConfigError(
            f"{field} = {name!r}: name the component, e.g. '{quantity}[{names[0] if names else 'motor 1'}]'"
        )
    if quantity in ("k_e", "stiffness", "t_f") and not names:
        raise ConfigError(f"{field} = {name!r}: the model has no components")
    if quantity in CONTACT_LAW_OF and CONTACT_LAW_OF[quantity] not in model.projectile.components.contact:
        raise ConfigError(f"{field} = {name!r}: no component has contact = {CONTACT_LAW_OF[quantity]!r}")
    if quantity == "stack_hardening" and model.stacking != "geometric":
        raise ConfigError(f"{field} = {name!r}: needs model.stacking = 'geometric'")
    if quantity in _TARGET and not model.hard:
        raise ConfigError(f"{field} = {name!r}: the target is rigid; {quantity} needs a deformable target")
    return Input(name, quantity)


def _where(inp: Input):
    """Accessor of the model leaf an input lives in (velocity has none)."""
    q = inp.quantity
    return {
        "gamma": lambda m: m.target.gamma,
        "xi": lambda m: m.target.xi,
        "m_t": lambda m: m.target.mass,
        "k_t": lambda m: m.target.stiffness,
        "c_t": lambda m: m.target.damping,
        "k_e": lambda m: m.projectile.components.stiffness,
        "stiffness": lambda m: m.projectile.components.stiffness,
        "t_f": lambda m: m.projectile.components.duration,
        "yield_force": lambda m: m.projectile.components.yield_force,
        "hardening": lambda m: m.projectile.components.hardening,
        "unloading_stiffness": lambda m: m.projectile.components.unloading_stiffness,
        "hardening_exponent": lambda m: m.projectile.components.exponent,
        "stack_hardening": lambda m: m.stack_hardening,
        "mass": lambda m: m.projectile.components.mass,
        "x_plas": lambda m: m.x_plas,
        "burst_scale": lambda m: m.projectile.structure.burst_scale,
        "mass_scale": lambda m: m.projectile.structure.mass_scale,
    }[q]


def nominal(model: DroneStrikeModel, velocity: float, inp: Input) -> float:
    """The input's current value [SI] in `model` at impact velocity `velocity`."""
    if inp.quantity == "velocity":
        return float(velocity)
    if inp.quantity == "position":
        return float(model.projectile.components.start[inp.index])
    value = np.asarray(_where(inp)(model))
    if value.ndim and inp.index is None:
        value = value[_law_mask(model, inp)]
        if not np.allclose(value, value[0]):
            raise ConfigError(
                f"input = {inp.name!r}: the components have different values {value.tolist()}; "
                f"name one, e.g. '{inp.quantity}[{model.projectile.components.names[0]}]'"
            )
        return float(value[0])
    return float(value[inp.index] if value.ndim else value)


def apply(model: DroneStrikeModel, velocity, inputs, values):
    """`(model, velocity)` with `values[j]` [SI] put in for `inputs[j]` (traceable)."""
    for inp, x in zip(inputs, values, strict=True):
        q = inp.quantity
        if q == "velocity":
            velocity = x
        elif q == "position":
            comp = model.projectile.components
            shift = x - comp.start[inp.index]
            model = eqx.tree_at(
                lambda m: (m.projectile.components.start, m.projectile.components.end),
                model,
                (comp.start.at[inp.index].add(shift), comp.end.at[inp.index].add(shift)),
            )
        elif q == "unloading_stiffness":
            # The components set get a k_u of their own (no longer their stiffness).
            comp = model.projectile.components
            mask = _law_mask(model, inp) if inp.index is None else np.arange(comp.count) == inp.index
            x = jnp.asarray(x, dtype=comp.unloading.dtype)
            new = dataclasses.replace(
                comp,
                unloading=jnp.where(jnp.asarray(mask), x, comp.unloading_stiffness),
                unloading_follows=tuple(
                    bool(f and not s) for f, s in zip(comp.unloading_follows, mask, strict=True)
                ),
            )
            model = eqx.tree_at(lambda m: m.projectile.components, model, new)
        else:
            where = _where(inp)
            old = where(model)
            x = jnp.asarray(x, dtype=old.dtype)
            if old.ndim and inp.index is None:
                new = jnp.where(jnp.asarray(_law_mask(model, inp)), x, old)
            elif old.ndim:
                new = old.at[inp.index].set(x)
            else:
                new = x
            model = eqx.tree_at(where, model, new)
    return model, velocity


def _law_mask(model: DroneStrikeModel, inp: Input) -> np.ndarray:
    """Components an input without a component name sets: those whose law has the quantity."""
    contact = model.projectile.components.contact
    law = CONTACT_LAW_OF.get(inp.quantity)
    return np.asarray([law is None or c == law for c in contact], dtype=bool)


def check_values(inp: Input, values, model: DroneStrikeModel, field: str | None = None) -> None:
    """Check concrete values [SI] of an input before any solve (`ConfigError` otherwise)."""
    field = field or inp.name
    arr = np.asarray(values, dtype=float)
    bad = ~np.isfinite(arr)
    rule = QUANTITIES[inp.quantity].rule
    if rule == "positive":
        bad |= ~(arr > 0)
        text = "must be > 0"
    elif rule == "non_negative":
        bad |= ~(arr >= 0)
        text = "must be >= 0"
    elif rule == "gamma":
        bad |= ~((arr > 0) & (arr <= np.pi))
        text = "must lie in (0, 180] deg"
    elif rule == "exponent":
        bad |= ~((arr >= 0.1) & (arr <= 10.0))
        text = "must lie in [0.1, 10]"
    elif rule == "xi":
        bad |= ~(np.abs(arr) < np.pi / 2)
        text = "must lie in (-90, 90) deg"
    else:  # position: the whole window inside the projectile
        comp = model.projectile.components
        width = float(comp.end[inp.index] - comp.start[inp.index])
        length = float(model.projectile.length)
        bad |= ~((arr >= 0) & (arr + width <= length * (1 + 1e-12)))
        text = f"the window [start, start + {width:.6g} m] must lie inside the projectile [0, {length:.6g} m]"
    if np.any(bad):
        shown = arr[bad][:5]
        raise ConfigError(f"{field} = {np.array2string(shown, precision=6)} {inp.unit}: {text}")
