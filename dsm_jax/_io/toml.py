"""TOML input tables: reading a file and refusing unknown keys (shared by configs and studies)."""

import difflib
import tomllib
from pathlib import Path

from .._errors import ConfigError


def check_keys(table, allowed, where: str) -> None:
    """Raise `ConfigError` unless `table` is a table whose keys are all in `allowed`."""
    if not isinstance(table, dict):
        raise ConfigError(f"{where} = {table!r}: must be a table")
    for key in table:
        if key not in allowed:
            close = difflib.get_close_matches(key, sorted(allowed), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ConfigError(f"{where}.{key}: unknown key (allowed: {', '.join(sorted(allowed))}){hint}")


def read_toml(path, what: str) -> dict:
    """Parse the TOML file `path`; `what` names it in errors (`"config"`, `"study"`)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{what} = {str(path)!r}: no such file")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: not valid TOML ({err})") from None
