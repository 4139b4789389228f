"""The `dsm-jax` command line: `predict`, `classify`, `compare`, `calibrate`, `sweep`, `sweep-merge`,
`sensitivity`, `presets`.

The parser ([`dsm_jax._cli.parser`][]) imports nothing heavy; the command's own module (one
per command) is imported only once its arguments parsed, so `--help` does not import JAX.
"""

import gc
import importlib
import sys

from .._errors import ConfigError, SolveError
from .parser import COMMANDS, build_parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        command = importlib.import_module(f".{COMMANDS[args.command]}", __package__)
        return command.run(args)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except SolveError as err:
        print(f"solve failed: {err}", file=sys.stderr)
        return 3


def console() -> None:
    """The `dsm-jax` executable: [`main`][], then exit with its code.

    Before the interpreter shuts down, the objects still alive are frozen out of the garbage
    collector (`gc.freeze`): its last collections walk JAX's, XLA's and matplotlib's object
    graphs to free memory that the exit frees anyway, 0.8-1.2 s of a warm 6 s `calibrate`
    (0.27 s after the freeze). Exit handlers and finalisers still run.
    """
    code = main()
    gc.freeze()
    sys.exit(code)


if __name__ == "__main__":
    console()
