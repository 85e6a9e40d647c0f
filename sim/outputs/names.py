"""The one rule for the names of output files.

    NAME-VARIANT-LAW-WHAT[-OPTION...].EXT

- NAME: the scenario's `name`; VARIANT: its avoidance variant (`paper`, `clearance`);
- LAW: its law, a registered name or a file law's class name; `laws` for what covers
  every law (`compare-laws`); the two panels of a side-by-side video joined by `+`
  in the place they vary (`paper+clearance`, `lyapunov+cbf`);
- WHAT: what the file is: `kinematic` or `dynamic` (a run report), `figure`, `video`,
  `demo` (the demo's video, its `-still` and `-preview`), `compare` (and a figure of it:
  `compare-paths`, ...), `roa`, `params`, `physics`, `sample`, `physics-sample`, `stress`,
  `stress-grid`,
  `bench-map`, `bench-physics-map`;
- OPTION: each option that makes the content differ from the command's defaults, in
  the command's fixed order (a camera, a torque limit, a frame rate, ...).

So a name says what made the file, no two commands' defaults give the same name to
different content, and a file of the paper's scenario, variant and law is named like
any other (nothing is dropped because it is the default).
"""

from __future__ import annotations

from numbers import Integral

from sim.scenario import Scenario


def output_stem(scenario: Scenario, what: str, *options: str) -> str:
    """The stem of `scenario`'s output `what`, with the options that changed it (empty
    ones left out)."""
    return join(scenario.name, scenario.variant, scenario.law_label, what, *options)


def join(name: str, variant: str, law: str, what: str, *options: str) -> str:
    """NAME-VARIANT-LAW-WHAT[-OPTION...], the empty options left out."""
    return "-".join((name, variant, law, what, *(o for o in options if o)))


def end_time(scenario: Scenario, t_final: float | None) -> str:
    """The token of an end time other than the scenario file's (`t16s`); empty for None
    or the file's own."""
    return "" if t_final is None or t_final == scenario.t_final else number(t_final, "s", "t")


def number(value: float, unit: str = "", label: str = "") -> str:
    """An option's token: LABEL, the value (`exact`), its UNIT: `fps20`, `500Nm`."""
    return f"{label}{exact(value)}{unit}"


def exact(value: float) -> str:
    """The value in `g` format where that reads back as the value (`1e-05`, `20`), else
    in full (`1.0000001`, `18446744073709551617`): `g` keeps six digits, and two results
    whose values differ beyond them would otherwise share a name and replace each other."""
    try:
        short = f"{value:g}"
    except OverflowError:  # a whole number past a float's range, which `g` goes through
        return str(value)
    if float(short) == value:
        return short
    return str(int(value)) if isinstance(value, Integral) else repr(float(value))
