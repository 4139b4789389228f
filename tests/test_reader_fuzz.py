"""Fuzzing the curve readers: every input gives a curve or a ConfigError, quickly.

The inputs are the fixtures of tests/fixtures/curves mutated with fixed seeds (byte flips,
insertions, deletions, truncations, repeated and shuffled lines), plus the cases that broke
earlier readers: lines over the csv module's field limit, header cells with tens of
thousands of inner spaces, huge headers, long tokens where units go, binary garbage (with
and without the LSDA and Fortran-record signatures), NULs, and the fixtures re-encoded
(UTF-16/32 with and without a byte-order mark, UTF-8 with a BOM, Latin-1). Each input is read
with and without units given; the only outcomes allowed are a `ReferenceCurve` or a
`ConfigError`, each within `TIME_LIMIT` seconds. The default run takes a few hundred inputs;
`-m slow` runs over 10,000.
"""

import pathlib
import random
import signal
import time
import warnings

import pytest

from dsm_jax._curves.curve import ReferenceCurve
from dsm_jax._curves.readers import read_curve
from dsm_jax._errors import ConfigError

FIXTURES = pathlib.Path(__file__).parent / "fixtures" / "curves"
SOURCES = sorted(p for p in FIXTURES.iterdir() if p.is_file() and p.suffix != ".py")
TIME_LIMIT = 2.0  # s per read
HARD_LIMIT = 20  # s: a read still running then is stopped and reported as a hang
CALLS = ({}, {"unit_system": "mm-ms-kg-kN"})


def _flip(rng, data):
    data = bytearray(data)
    for _ in range(rng.randint(1, 8)):
        if data:
            data[rng.randrange(len(data))] = rng.randrange(256)
    return bytes(data)


def _insert(rng, data):
    at = rng.randrange(len(data) + 1)
    junk = rng.choice(
        [
            bytes(rng.randrange(256) for _ in range(rng.randint(1, 16))),
            rng.choice([b",", b";", b"\t", b'"', b" ", b"\n", b"[", b"(", b"/", b"_", b"e", b"-", b"*", b"#"])
            * rng.randint(1, 50),
            b"nan",
            b"NoValue",
            b"1e999",
            b"{BEGIN LEGEND}\n",
            b"{END LEGEND}\n",
            b"XYDATA, x\n",
            b"ENDATA\n",
            b" slave 1 time 1.0 x 1 y 2 z\n",
            b" MAXIMUM 1 2\n",
        ]
    )
    return data[:at] + junk + data[at:]


def _delete(rng, data):
    if not data:
        return data
    a = rng.randrange(len(data))
    return data[:a] + data[a + rng.randint(1, 64) :]


def _truncate(rng, data):
    return data[: rng.randrange(len(data) + 1)]


def _lines(rng, data):
    lines = data.split(b"\n")
    k = rng.randrange(len(lines))
    how = rng.randrange(4)
    if how == 0:
        lines.insert(k, lines[rng.randrange(len(lines))])
    elif how == 1:
        del lines[k]
    elif how == 2:
        rng.shuffle(lines)
    else:
        lines[k] = lines[k] * rng.randint(2, 50)
    return b"\n".join(lines)


MUTATIONS = (_flip, _insert, _delete, _truncate, _lines)


def _special(rng, data, name):
    """The inputs that broke earlier readers, built around a fixture's content."""
    lines = data.split(b"\n")
    k = rng.randrange(len(lines))
    choice = rng.randrange(14)
    if choice == 0:  # a quoted field over the csv module's 131,072-character limit
        lines[k] = b'"' + b"9" * rng.randint(131_073, 200_000) + b'",1'
    elif choice == 1:  # a header cell with tens of thousands of inner spaces
        lines[k] = b"time [" + b" " * rng.randint(20_000, 50_000) + b"x,force"
    elif choice == 2:
        lines[k] = b"t" + b" " * 40_000 + b"in" + b" " * 40_000 + b"ms,f_" + b"k" * 40_000
    elif choice == 3:  # a 140k-character header
        lines.insert(0, b",".join(b"name%d [ms]" % i for i in range(14_000)))
    elif choice == 4:  # long tokens where units go
        lines.insert(0, b"time_" + b"m" * rng.randint(1000, 60_000) + b",force (" + b"kN*" * 10_000 + b")")
    elif choice == 5:
        lines[k] = b"1," * rng.randint(50_000, 150_000)
    elif choice == 6:  # binary garbage
        return bytes(rng.randrange(256) for _ in range(rng.randint(1, 4096)))
    elif choice == 7:  # garbage behind an LSDA header
        return b"\x08\x08\x08\x01\x01\x01\x00\x00" + bytes(
            rng.randrange(256) for _ in range(rng.randint(0, 2048))
        )
    elif choice == 8:  # Fortran record framing (as an OpenRadioss T01)
        title = b"TITLE " * 10
        n = len(title).to_bytes(4, "big")
        return n + title + n + bytes(rng.randrange(256) for _ in range(rng.randint(0, 512)))
    elif choice == 9:
        return data.replace(b"\n", b"\x00\n", rng.randint(1, 5))
    elif choice == 10:
        return b"\r".join(lines)
    elif choice == 11:
        return b" " * rng.randint(10_000, 200_000) + data
    elif choice == 12:
        lines[k] = lines[k] + b" " + b"e" * rng.randint(10_000, 100_000)
    else:
        lines[k] = b"(" * 30_000 + b"ms" + b")" * 30_000
    return b"\n".join(lines)


def _encoded(rng, data):
    text = data.decode("utf-8", errors="replace")
    encoding = rng.choice(["utf-16", "utf-16-le", "utf-16-be", "utf-32", "utf-8-sig", "latin-1"])
    return text.encode(encoding, errors="replace")


def make_inputs(count: int, seed: int):
    """`count` (name, bytes) inputs, the same for the same seed."""
    rng = random.Random(seed)
    out = []
    for i in range(count):
        src = SOURCES[i % len(SOURCES)]
        data = src.read_bytes()
        kind = rng.random()
        if kind < 0.12:
            data = _special(rng, data, src.name)
        elif kind < 0.2:
            data = _encoded(rng, data)
        else:
            for _ in range(rng.randint(1, 4)):
                data = rng.choice(MUTATIONS)(rng, data)
        out.append((src.name, data))
    return out


class _Hang(Exception):
    pass


def _alarm(signum, frame):
    raise _Hang


def fuzz(tmp_path, count: int, seed: int):
    """Read every input with each of CALLS; return (reads, curves, slowest (s, name, call))."""
    failures, slowest, reads, curves = [], (0.0, None, None), 0, 0
    previous = signal.signal(signal.SIGALRM, _alarm)
    try:
        for i, (name, data) in enumerate(make_inputs(count, seed)):
            folder = tmp_path / f"{i:05d}"
            folder.mkdir()
            path = folder / name
            path.write_bytes(data)
            for kwargs in CALLS:
                start = time.perf_counter()
                signal.alarm(HARD_LIMIT)
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        warnings.simplefilter("error", ResourceWarning)
                        result = read_curve(path, **kwargs)
                    assert isinstance(result, ReferenceCurve)
                    curves += 1
                except ConfigError as err:
                    assert str(path) in str(err) or "unit_system" in str(err), str(err)[:300]
                    assert len(str(err)) < 2000, f"{len(str(err))}-character message"
                except _Hang:
                    failures.append(f"input {i} ({name}, {kwargs}): still running after {HARD_LIMIT} s")
                except Exception as err:  # noqa: BLE001 - what the test looks for
                    failures.append(f"input {i} ({name}, {kwargs}): {type(err).__name__}: {str(err)[:200]}")
                finally:
                    signal.alarm(0)
                elapsed = time.perf_counter() - start
                reads += 1
                if elapsed > slowest[0]:
                    slowest = (elapsed, f"input {i} ({name})", kwargs)
                if elapsed > TIME_LIMIT:
                    failures.append(f"input {i} ({name}, {kwargs}): {elapsed:.2f} s (limit {TIME_LIMIT} s)")
            for child in folder.iterdir():
                child.unlink()
            folder.rmdir()
    finally:
        signal.signal(signal.SIGALRM, previous)
    assert not failures, f"{len(failures)} failure(s) in {reads} reads:\n" + "\n".join(failures[:30])
    return reads, curves, slowest


def test_fuzzed_readers_raise_only_config_errors(tmp_path):
    reads, curves, slowest = fuzz(tmp_path, count=300, seed=20240615)
    assert reads == 600
    assert curves > 0  # some mutations leave a readable file
    print(f"{reads} reads, {curves} curves, slowest {slowest[0]:.3f} s ({slowest[1]}, {slowest[2]})")


@pytest.mark.slow
def test_fuzzed_readers_ten_thousand_inputs(tmp_path):
    reads, curves, slowest = fuzz(tmp_path, count=10_000, seed=7)
    print(f"{reads} reads, {curves} curves, slowest {slowest[0]:.3f} s ({slowest[1]}, {slowest[2]})")
