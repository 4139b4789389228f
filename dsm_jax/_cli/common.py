"""What several commands share: the scenario arguments, warnings on stderr, and library
messages put in the command line's terms (flags, not Python arguments)."""

import contextlib
import importlib
import re
import sys
import threading
from collections.abc import Iterator

from .._errors import ConfigError


def scenario(args):
    """The [`Scenario`][] of `CONFIG.toml` or `--preset NAME` (exactly one of them)."""
    from .._io.config import load_config, preset

    if (args.config is None) == (args.preset is None):
        raise ConfigError("give either CONFIG.toml or --preset NAME (not both, not neither)")
    return preset(args.preset) if args.preset else load_config(args.config)


def prefetch_figures() -> None:
    """Import matplotlib (figures, the Agg canvas) in a background thread, for a command that
    draws only at its end: the import (0.5 s) then runs while the solves hold no interpreter
    lock, instead of after them."""
    modules = ("matplotlib.figure", "matplotlib.backends.backend_agg")
    threading.Thread(target=lambda: [importlib.import_module(m) for m in modules], daemon=True).start()


def print_warnings(caught) -> None:
    """Each caught warning on stderr, `warning: ...`."""
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)


def in_flags(text: str, flags: dict[str, str]) -> str:
    """`text` with each Python argument of `flags` written as its CLI flag.

    `time_unit = 'x'` -> `--time-unit = 'x'`, `time_unit='ms'` -> `--time-unit 'ms'`,
    `give unit_system= or ...` -> `give --unit-system or ...`; keys of a file
    (`impact.velocity`, `sweep.output`) are left alone.
    """
    if not flags:
        return text
    names = "|".join(re.escape(n) for n in sorted(flags, key=len, reverse=True))

    def flag(match) -> str:
        name, spaced, value = match.group(1), match.group(2), match.group(3)
        if spaced:
            return f"{flags[name]} = "
        return f"{flags[name]} " if value else flags[name]

    pattern = rf"(?<![\w.\-])({names})(?:(\s+=\s*)|=(?=([\"'\w-]))?)"
    return re.sub(pattern, flag, text)


@contextlib.contextmanager
def flag_terms(flags: dict[str, str]) -> Iterator[None]:
    """Re-raise a `ConfigError` from the library with its Python arguments named as flags."""
    try:
        yield
    except ConfigError as err:
        raise ConfigError(in_flags(str(err), flags)) from None
