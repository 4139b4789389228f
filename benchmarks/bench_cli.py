"""Whole-process timings of the `dsm-jax` commands, with JAX's compilation cache cold and warm.

Each run is a fresh process, `python -m dsm_jax._cli.main ARGS` (what the `dsm-jax` entry
point runs) started from the root of the repository holding this file, so that a checkout
benchmarks its own code; its outputs go to a temporary folder. Cold: `DSM_JAX_CACHE_DIR` is a new, empty folder for every run (every
program compiled). Warm: one untimed run fills a cache folder, then every timed run reads it.
Cold and warm runs alternate, so that a change of the machine's load shows in both columns.
The table gives the median (and range) of `--repeat` runs of each; `--write` puts it into
benchmarks/README.md.

    python -m benchmarks.bench_cli [--repeat 5] [--repeat-heavy 3] [--only predict,sweep] [--write]
"""

import argparse
import datetime
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.readme_section import write_section

ROOT = Path(__file__).resolve().parents[1]
DSM_JAX = [sys.executable, "-m", "dsm_jax._cli.main"]
#: The commands that take tens of seconds a run (`--repeat-heavy`).
HEAVY = ("calibrate", "sweep", "sensitivity")

#: name -> (command line shown, arguments; "{out}" is the run's temporary output folder)
COMMANDS = {
    "help": ("dsm-jax --help", ["--help"]),
    "predict": (
        "dsm-jax predict --preset substitute_rigid_k6",
        ["predict", "--preset", "substitute_rigid_k6"],
    ),
    "calibrate": (
        "dsm-jax calibrate calibration/motor_ke_tf.toml",
        ["calibrate", "calibration/motor_ke_tf.toml", "--output", "{out}/calibration"],
    ),
    "sweep": (
        "dsm-jax sweep examples/sweep_velocity.toml",
        ["sweep", "examples/sweep_velocity.toml", "--output", "{out}/sweep.csv"],
    ),
    "sensitivity": (
        "dsm-jax sensitivity examples/sensitivity_k6.toml",
        ["sensitivity", "examples/sensitivity_k6.toml", "--output", "{out}/sensitivity.json"],
    ),
}


def run_once(args: list[str], cache: Path) -> float:
    """Seconds of one `dsm-jax ARGS` process with `DSM_JAX_CACHE_DIR=cache` (outputs discarded)."""
    with tempfile.TemporaryDirectory(prefix="dsm-bench-out-") as out:
        argv = [*DSM_JAX, *(a.replace("{out}", out) for a in args)]
        env = {**os.environ, "DSM_JAX_CACHE_DIR": str(cache)}
        start = time.perf_counter()
        done = subprocess.run(argv, cwd=ROOT, env=env, capture_output=True, text=True)
        seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return seconds


def entries(folder: Path) -> int:
    return sum(1 for p in folder.rglob("*") if p.is_file())


def bench(args: list[str], repeat: int, scratch: Path) -> dict:
    """Cold and warm timings (s) of `repeat` runs each, and the warm cache's entry count."""
    warm = scratch / "warm"
    run_once(args, warm)  # fill the cache
    cold_t, warm_t = [], []
    for i in range(repeat):
        cold = scratch / f"cold-{i}"
        cold_t.append(run_once(args, cold))
        shutil.rmtree(cold, ignore_errors=True)
        warm_t.append(run_once(args, warm))
    return {"cold": cold_t, "warm": warm_t, "entries": entries(warm)}


def cell(times: list[float]) -> str:
    med = statistics.median(times)
    digits = 2 if med < 10 else 1
    if len(times) == 1:
        return f"{med:.{digits}f} s"
    return f"{med:.{digits}f} s ({min(times):.{digits}f}-{max(times):.{digits}f})"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="timed runs of each kind (median)")
    parser.add_argument(
        "--repeat-heavy", type=int, help="runs of calibrate, sweep, sensitivity (default --repeat)"
    )
    parser.add_argument("--only", default=",".join(COMMANDS), help="commands, comma-separated")
    parser.add_argument("--write", action="store_true", help="write the table into benchmarks/README.md")
    args = parser.parse_args()
    names = [n.strip() for n in args.only.split(",") if n.strip()]
    unknown = sorted(set(names) - set(COMMANDS))
    if unknown:
        parser.error(f"--only: unknown command(s) {', '.join(unknown)}; known: {', '.join(COMMANDS)}")
    load_start = os.getloadavg()[0]
    rows = []
    with tempfile.TemporaryDirectory(prefix="dsm-bench-cache-") as scratch:
        for name in names:
            shown, argv = COMMANDS[name]
            repeat = args.repeat_heavy if name in HEAVY and args.repeat_heavy else args.repeat
            result = bench(argv, repeat, Path(scratch) / name)
            rows.append((shown, result))
            print(f"{shown}: cold {cell(result['cold'])}, warm {cell(result['warm'])}", flush=True)
    load_end = os.getloadavg()[0]
    import jax

    lines = [
        f"Machine: {platform.machine()}, {os.cpu_count()} cores shared with other users (load average "
        f"{load_start:.1f} at the start, {load_end:.1f} at the end); Python {platform.python_version()}, "
        f"jax {jax.__version__}; {datetime.date.today().isoformat()}. Median (range) of the runs "
        "(whole processes); cold: an empty `DSM_JAX_CACHE_DIR` every run; warm: the cache "
        "filled by one untimed run.",
        "",
        "| command | runs | cold cache | warm cache | warm / cold | cache entries |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for shown, r in rows:
        ratio = statistics.median(r["warm"]) / statistics.median(r["cold"])
        lines.append(
            f"| `{shown}` | {len(r['cold'])} | {cell(r['cold'])} | {cell(r['warm'])} | {ratio:.2f} | {r['entries']} |"
        )
    table = "\n".join(lines)
    print(table)
    if args.write:
        write_section(
            "cli", table, "Command line, cold and warm cache (`python -m benchmarks.bench_cli --write`)"
        )


if __name__ == "__main__":
    main()
