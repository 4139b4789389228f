"""The `dsm-jax` command line: `predict`, `classify`, `compare`, `calibrate`, `sweep`, `sweep-merge`,
`sensitivity`, `presets`.

The parser ([`dsm_jax._cli.parser`][]) imports nothing heavy; the command's own module (one
per command) is imported only once its arguments parsed, so `--help` does not import JAX.
"""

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


if __name__ == "__main__":
    sys.exit(main())
