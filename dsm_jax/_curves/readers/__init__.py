"""Read reference force-time curves from FE and test output files.

[`read_curve`][] returns a [`ReferenceCurve`][] in SI units (time in s, force in N) whatever
the file, with its provenance in `meta`. The format is detected from the content unless
`format=` is given:

- `"csv"`: CSV/TXT tables with a header, any delimiter (`,` `;` tab, whitespace), `#`
  comments; also the `time_s,force_N` files of `dsm-jax predict`, Abaqus CFN/RF history CSVs
  and HyperGraph CSV exports. Select keys `time_column`, `force_column`.
- `"rcforc"`: LS-DYNA `rcforc` (ASCII contact resultant forces). Keys `interface`, `side`,
  `component`.
- `"radioss"`: OpenRadioss time histories converted by `th_to_csv`. Keys `column`,
  `time_column`.
- `"abaqus"`: Abaqus XY data reports (`.rpt`). Keys `time_column`, `force_column`.
- `"hypergraph"`: Altair HyperGraph `.col` column files (keys `time_column`, `force_column`)
  and `XYDATA` ... `ENDATA` blocks (key `curve`: name or index, default the first).
- `"binout"`: LS-DYNA `binout` through the optional `lasso-python` package: `branch`
  `"rcforc"` (default; keys as for rcforc), `"rwforc"` (rigid wall forces, components
  `"resultant"`, `"x"`, `"y"`, `"z"`, `"normal"`) or `"secforc"` (section forces); for the
  last two `interface` is the wall or section id.

**Units.** A table header may carry units: `time [ms]`, `time (ms)`, `time_ms`, `t_s`,
`Force [kN]`, `force_kN`, `t/ms`, or a units row under the header (`[ms]  [kN]`).
`time_unit=`/`force_unit=` fill in or override them (a CurveWarning says when they
disagree with the header), and `unit_system=` names a consistent FE unit system
(length-time-mass-force: `"mm-ms-kg-kN"`, `"mm-s-t-N"`, `"m-s-kg-N"`, `"mm-ms-g-N"`, or
any other consistent one; `"SI"` is `"m-s-kg-N"`), which gives both. Files without units
(rcforc, binout, Radioss, Abaqus, HyperGraph blocks) need `unit_system=` or both units.

**Selection.** Columns are picked by name or 0-based index; by default the first column whose
name starts with `t`/`time` (or is `X`) is the time and the first other one starting with
`f`/`force`/`fz`/`load`/`rf`/`cfn` (or the only other column) is the force. A leading `-`
(`force_column="-CFN3"`, `component="-z"`) flips the sign; `meta["sign"]` records it.

**LS-DYNA rcforc.** One line per interface, side and output time (`slave`/`master` in older
writers, `SURFA`/`SURFB` in newer ones, extra `key value` fields such as moments ignored).
`interface` is the entity number (or its legend title; default: the first interface with
data), `side` is `"SURFA"` (= `"slave"`, default) or `"SURFB"` (= `"master"`), `component`
is `"resultant"` (default, sqrt(x^2 + y^2 + z^2)), `"x"`, `"y"`, `"z"` or a sign-flipped
`"-z"`. Single-surface contacts (e.g. *CONTACT_AUTOMATIC_SINGLE_SURFACE) write no forces to
rcforc: to measure the drone-structure force in such a model, define a force transducer
(*CONTACT_FORCE_TRANSDUCER_PENALTY) on the surfaces of interest and read its interface.

**OpenRadioss.** Time histories store some contact variables as impulses (cumulative): a
column that never decreases (or never increases) over the whole record draws a CurveWarning;
differentiate it or pick the force variable.

**Invalid rows.** NaN or missing values (`NoValue`, empty cells), and repeated or decreasing
times are errors naming the line, unless `drop_invalid=True`, which drops those rows (the
later of two equal times) with a CurveWarning giving the count. Malformed lines (truncated,
text in a number field) are always errors. No filter is applied (`meta["filter"] = "none"`).

**Signatures.** Formats are told apart by content: the LSDA header of a binout, the force
lines of an rcforc, the headings of the other LS-DYNA ASCII files (`nodout`, `glstat`,
`secforc`, ... : refused by name, they hold no contact forces), the Fortran records of an
OpenRadioss `T01` binary (refused: convert it with `th_to_csv`), UTF-16/UTF-32 text (with or
without a byte-order mark) read as text. Any file the readers cannot use gives a
`ConfigError` naming the file, the line and what was expected; the work is linear in the
size of the file (header cells over 1000 characters are refused before any unit parsing).

**One registry.** [`formats`][] lists the format names and [`reader_keys`][] the selection
keys (of one format, or of all): the calibration study schema and the CLI derive their key
lists from them.
"""

from ._read import detect_format, read_curve
from ._registry import FORMATS, READERS, Reader, formats, reader_keys

__all__ = ["FORMATS", "READERS", "Reader", "detect_format", "formats", "read_curve", "reader_keys"]
