"""Build the notebooks from their sources in `src/` and (optionally) execute them in place.

The sources are plain Python in the "percent" format: a line `# %%` starts a code cell,
`# %% [markdown]` a markdown cell whose lines carry a leading `# `. Everything before the
first marker is a header for the reader of the source and is not copied.

    python notebooks/build.py                 # write and execute every notebook
    python notebooks/build.py 02 05           # only those whose name starts with 02 or 05
    python notebooks/build.py --no-execute    # write the .ipynb without outputs

Executing stores the outputs in the .ipynb (what a reader sees on GitHub); CI re-runs the
notebooks with `python -m pytest --nbmake notebooks`, so stored outputs cannot go stale
unnoticed. Each notebook runs in `notebooks/` as its working directory, as under nbmake.
"""

import argparse
import sys
import time
from pathlib import Path

import nbformat

HERE = Path(__file__).resolve().parent
SOURCES = HERE / "src"
#: Stored notebooks above this size are reported (figures too large, arrays printed).
MAX_BYTES = 300_000


def parse(text: str) -> list[tuple[str, str]]:
    """Split a percent-format source into `(kind, source)` cells."""
    cells: list[tuple[str, list[str]]] = []
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("# %%"):
            kind = "markdown" if "[markdown]" in stripped else "code"
            cells.append((kind, []))
        elif cells:
            kind, lines = cells[-1]
            if kind == "markdown":
                if line.startswith("# "):
                    line = line[2:]
                elif line.strip() == "#":
                    line = ""
            lines.append(line)
    out = []
    for kind, lines in cells:
        while lines and not lines[-1].strip():
            lines.pop()
        while lines and not lines[0].strip():
            lines.pop(0)
        if lines:
            out.append((kind, "\n".join(lines)))
    return out


def build(source: Path) -> nbformat.NotebookNode:
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.metadata["language_info"] = {"name": "python"}
    for i, (kind, text) in enumerate(parse(source.read_text())):
        new = nbformat.v4.new_markdown_cell if kind == "markdown" else nbformat.v4.new_code_cell
        nb.cells.append(new(text, id=f"cell-{i:02d}"))  # stable ids: clean diffs
    return nb


def execute(nb: nbformat.NotebookNode, timeout: int) -> nbformat.NotebookNode:
    from nbclient import NotebookClient

    client = NotebookClient(
        nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(HERE)}}
    )
    client.execute()
    for cell in nb.cells:
        cell.metadata.pop("execution", None)  # timestamps: noise in diffs
    return nb


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("only", nargs="*", help="name prefixes (e.g. 01 05)")
    parser.add_argument("--no-execute", action="store_true", help="write the notebooks without running them")
    parser.add_argument("--timeout", type=int, default=900, help="seconds per cell")
    args = parser.parse_args(argv)
    sources = sorted(SOURCES.glob("[0-9][0-9]_*.py"))
    if args.only:
        sources = [s for s in sources if any(s.name.startswith(p) for p in args.only)]
    if not sources:
        print("no matching sources in", SOURCES, file=sys.stderr)
        return 1
    status = 0
    for source in sources:
        nb = build(source)
        target = HERE / (source.stem + ".ipynb")
        start = time.perf_counter()
        if not args.no_execute:
            from nbclient.exceptions import CellExecutionError

            try:
                nb = execute(nb, args.timeout)
            except CellExecutionError as err:
                print(f"{target.name}: FAILED (not written)\n{str(err)[-3000:]}", file=sys.stderr)
                status = 1
                continue
        elapsed = time.perf_counter() - start
        nbformat.write(nb, target)
        size = target.stat().st_size
        note = "  TOO LARGE" if size > MAX_BYTES else ""
        print(f"{target.name}: {len(nb.cells)} cells, {size / 1e3:.0f} kB, {elapsed:.0f} s{note}")
        status |= int(size > MAX_BYTES)
    return status


if __name__ == "__main__":
    sys.exit(main())
