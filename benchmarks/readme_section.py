"""Write a benchmark's table into its own marked section of benchmarks/README.md."""

from pathlib import Path

README = Path(__file__).resolve().parent / "README.md"


def write_section(name: str, table: str, heading: str) -> None:
    """Replace the text between `<!-- NAME:begin -->` and `<!-- NAME:end -->` with `table`,
    appending the section under `heading` when the README does not have it yet."""
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    text = README.read_text(encoding="utf-8")
    if begin not in text:
        text = text.rstrip("\n") + f"\n\n## {heading}\n\n{begin}\n{end}\n"
    head, rest = text.split(begin)
    tail = rest.split(end, 1)[1]
    README.write_text(f"{head}{begin}\n{table}\n{end}{tail}", encoding="utf-8")
