"""Quantities with units, as found in input files, converted to SI floats (pint)."""

import functools

from .._errors import ConfigError
from .._quantities import SI_UNITS


@functools.cache
def registry():
    import pint

    return pint.UnitRegistry()


def _parse(field: str, text: str):
    import pint

    try:
        return registry().Quantity(text)
    except (pint.errors.PintError, ValueError, TypeError, AttributeError, SyntaxError) as err:
        raise ConfigError(f"{field} = {text!r}: not a quantity pint can read ({err})") from None


def to_si(field: str, value, kind: str, unit: str | None = None) -> float:
    """Convert `value` (a string such as `"107.4 m/s"`, or a number with `unit`) to SI.

    **Arguments:**

    - `field`: name of the input, used in error messages (`"impact.velocity"`).
    - `value`: a string with a unit, or a bare number when `unit` is given.
    - `kind`: a key of `SI_UNITS` (`"length"`, `"velocity"`, ...) or `"dimensionless"`.
    - `unit`: unit of a bare number (e.g. from a `*_unit` key of a table).

    **Returns:** the value in SI units, as a float.

    **Raises:** `ConfigError` naming the field, the value and the rule.
    """
    import pint

    if isinstance(value, bool):
        raise ConfigError(f"{field} = {value!r}: expected a quantity, not a boolean")
    if kind == "dimensionless":
        if isinstance(value, int | float) and unit is None:
            return float(value)
        target = ""
    else:
        target = SI_UNITS[kind]
    if isinstance(value, int | float):
        if unit is None:
            raise ConfigError(
                f'{field} = {value!r}: a bare number is ambiguous; give a unit, e.g. "{value} {target}"'
            )
        quantity = _parse(field, f"({value}) * ({unit})")
    elif isinstance(value, str):
        if unit is not None:
            raise ConfigError(f"{field} = {value!r}: give either a unit in the string or a unit key")
        quantity = _parse(field, value)
        if not isinstance(quantity, pint.Quantity):
            if kind == "dimensionless":
                return float(quantity)
            raise ConfigError(
                f'{field} = {value!r}: a bare number is ambiguous; give a unit, e.g. "{value} {target}"'
            )
    else:
        raise ConfigError(f'{field} = {value!r}: expected a string with a unit, e.g. "1 {target}"')
    try:
        return float(quantity.to(target).magnitude)
    except pint.errors.DimensionalityError:
        expected = kind if kind != "dimensionless" else "a dimensionless number"
        raise ConfigError(
            f"{field} = {value!r}: the unit {quantity.units:~} is not a {expected} "
            f"(expected something convertible to {target or '1'})"
        ) from None
