"""The ``ffntsm bound`` command: settling-time bounds, exact settling times, gains for a target.

A thin command: it parses options, calls :mod:`ffntsm_cli.model.bounds` for every number and renders
the result with rich (or as JSON with ``--json``). Modes, one per call:

* bounds (default): ``T_max`` of Lemma 1 (5), Theorem 1 (7), Lemma 2 (15) and Theorem 2 (20),
  the latter as printed and in the consistent reading, beside the paper's 4.881 s;
  ``--theorem 1|2`` or ``--lemma 1|2`` selects one;
* ``--settle Z0`` / ``--plot FILE`` (``.png``, ``.pdf`` or ``.svg``): exact ``T(z0)`` of
  systems (6) and (4) with their limits;
* ``--target T [--free a,b]``: the gains, scaled by one common factor, whose bound equals ``T``;
* ``CONFIG``: the bound of every controller of an experiment beside the measured settling time.

Parameters default to the paper's Section IV values; Theorem 1 / Lemma 1 use ``l1 = alpha1``,
``l2 = beta1`` unless ``--l1/--l2`` are given; Lemma 2's conventional FTSM (12)-(14) uses the
same gains and exponents (``alpha = alpha2``, ``gamma1 = n1``, ``k1bar = alpha1``,
``a1bar = m1``, ...) unless its own options are given.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from ffntsm_cli.cli.console import fail, out
from ffntsm_cli.model import bounds as B
from ffntsm_cli.model.errors import FfntsmError
from ffntsm_cli.model.params import parse_number

#: Section IV's parameters, as the options' defaults (strings: fractions are allowed).
DEFAULTS = {"alpha1": "1", "beta1": "1", "alpha2": "1", "beta2": "1",
            "m1": "9/5", "m2": "5/9", "n1": "9/5", "n2": "5/9"}
#: Lemma 2's parameters and the option each one defaults to.
LEMMA2_DEFAULTS = {"alpha": "alpha2", "beta": "beta2", "gamma1": "n1", "gamma2": "n2",
                   "k1bar": "alpha1", "k2bar": "beta1", "a1bar": "m1", "a2bar": "m2"}


@dataclass(frozen=True)
class Spec:
    """One result the command can print: its bound function and how to call it."""

    key: str
    title: str
    fn: Any
    args: tuple[str, ...]
    expression: str
    #: Aliases accepted in ``--free`` (the command's names for the function's gains).
    aliases: tuple[tuple[str, str], ...] = ()


SPECS = {
    "lemma1": Spec("lemma1", "Lemma 1 (4)", B.lemma1_bound, ("l1", "l2", "m1", "m2"),
                   "T_max = 1/(l1 (m1-1)) + 1/(l2 (1-m2))",
                   (("alpha1", "l1"), ("beta1", "l2"))),
    "theorem1": Spec("theorem1", "Theorem 1 (6)", B.theorem1_bound,
                     ("l1", "l2", "m1", "m2"),
                     "T_max = ln(1 + l2/l1)/(l2 (m1-1)) + ln(1 + l1/l2)/(l1 (1-m2))",
                     (("alpha1", "l1"), ("beta1", "l2"))),
    "lemma2": Spec("lemma2", "Lemma 2 FTSM", B.lemma2_tmax,
                   tuple(LEMMA2_DEFAULTS),
                   "T_max = 1/(alpha (gamma1-1)) + 1/(beta (1-gamma2))"
                   " + 1/(k1bar (a1bar-1)) + 1/(k2bar (1-a2bar))",
                   (("alpha2", "alpha"), ("beta2", "beta"), ("alpha1", "k1bar"),
                    ("beta1", "k2bar"))),
    "theorem2": Spec("theorem2", "Theorem 2", B.theorem2_tmax, tuple(DEFAULTS),
                     "T_max = T1 + T2, T1 = ln(1 + beta2/(2^((n1-1)/2) alpha2))/(beta2 (n1-1))"
                     " + ln(1 + alpha2/(2^((n2-1)/2) beta2))/(alpha2 (1-n2)),"
                     " T2 = the same with (alpha1, beta1, m1, m2)"),
}
CONSISTENT = ("T_max = eq. (7) with (alpha2, beta2, n1, n2) for the reaching law (17)"
              " + eq. (7) with (alpha1, beta1, m1, m2) for the sliding dynamics (27);"
              " no 2^((n-1)/2) factors")


def _paper_bound() -> float:
    """The 4.881 s that Section IV states for (20) with its parameters."""
    from ffntsm_cli.model.paper_values import BOUND

    return BOUND["proposed"]


# --------------------------------------------------------------------------------------------
# parameters


def _number(name: str, text: str) -> float:
    try:
        value = parse_number(text)
        return float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"--{name} = {text!r}: {exc}") from None


def resolve_parameters(given: dict[str, str | None]) -> dict[str, float]:
    """Every parameter of the command, from the options given and the defaults.

    Parameters
    ----------
    given : dict of str to str or None
        Option values as typed (``"7/9"`` allowed); None for an option not given.

    Returns
    -------
    dict of str to float
        ``alpha1 ... n2``, ``l1, l2`` and Lemma 2's ``alpha ... a2bar``.

    Raises
    ------
    ValueError
        For a value that is not a number or a fraction.
    """
    p = {k: _number(k, given.get(k) or v) for k, v in DEFAULTS.items()}
    p["l1"] = _number("l1", given["l1"]) if given.get("l1") is not None else p["alpha1"]
    p["l2"] = _number("l2", given["l2"]) if given.get("l2") is not None else p["beta1"]
    for k, src in LEMMA2_DEFAULTS.items():
        p[k] = _number(k, given[k]) if given.get(k) is not None else p[src]
    return p


def _named(msg: str, derived) -> str:
    """``msg`` with a parameter that was not given, but taken from another option, named as
    such (``l1 = -1`` becomes ``l1 (from --alpha1) = -1``)."""
    sources = {"l1": "alpha1", "l2": "beta1", **LEMMA2_DEFAULTS}
    for name in derived:
        if msg.startswith(f"{name} = "):
            return f"{name} (from --{sources[name]}) = " + msg[len(f"{name} = "):]
    return msg


def _kwargs(spec: Spec, params: dict[str, float], reading: str) -> dict[str, Any]:
    kw: dict[str, Any] = {a: params[a] for a in spec.args}
    if spec.key == "theorem2":
        kw["reading"] = reading
    return kw


def _is_paper(params: dict[str, float]) -> bool:
    return all(math.isclose(params[k], _number(k, v), rel_tol=1e-12)
               for k, v in DEFAULTS.items())


# --------------------------------------------------------------------------------------------
# records (the JSON objects; the tables render the same data)


def _record(key: str, bound: B.Bound, expression: str) -> dict[str, Any]:
    return {"bound": key, "formula": bound.formula, "equation": bound.equation,
            "expression": expression, "t_max": bound.t_max, "parts": dict(bound.parts),
            "parameters": dict(bound.parameters)}


def bound_record(spec: Spec, params: dict[str, float]) -> dict[str, Any]:
    """The JSON object of one result (Theorem 2: printed reading, with the consistent one).

    Raises
    ------
    ValueError
        When a parameter is outside the result's range (the message names the theorem).
    """
    if spec.key != "theorem2":
        return _record(spec.key, spec.fn(**_kwargs(spec, params, "")), spec.expression)
    printed = spec.fn(**_kwargs(spec, params, "printed"))
    consistent = spec.fn(**_kwargs(spec, params, "consistent"))
    rec = _record(spec.key, printed, spec.expression)
    rec["reading"] = "printed"
    rec["consistent"] = {"formula": consistent.formula, "expression": CONSISTENT,
                         "t_max": consistent.t_max, "parts": dict(consistent.parts)}
    paper = _paper_bound() if _is_paper(params) else None
    rec["paper"] = paper
    rec["difference"] = None if paper is None else {
        "printed": printed.t_max - paper, "consistent": consistent.t_max - paper}
    return rec


def _s(v: float | None, digits: int = 4) -> str:
    """A time in seconds: ``digits`` decimals from 1e-3 s to 1e6 s, else ``digits``
    significant digits (so that 1e-12 s is not shown as 0.0000 nor 1e200 s in 200 digits)."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if v == 0 or 1e-3 <= abs(v) < 1e6:
        return f"{v:.{digits}f}"
    return f"{v:.{digits}g}"


def _parts(parts: dict[str, float]) -> str:
    return " + ".join(f"{k} {_s(v)}" for k, v in parts.items())


def _params_text(params: dict[str, Any]) -> str:
    return ", ".join(f"{k} = {v:.6g}" for k, v in params.items())


def _bounds_table(records: list[dict], errors: list[tuple[str, str]]) -> None:
    table = Table(title="Settling-time bounds T_max")
    for head, just in (("result", "left"), ("eq.", "left"), ("T_max (s)", "right"),
                       ("parts (s)", "left"), ("paper (s)", "right"), ("diff (s)", "right")):
        table.add_column(head, justify=just)
    for rec in records:
        title = SPECS[rec["bound"]].title
        if rec["bound"] != "theorem2":
            table.add_row(title, rec["equation"], _s(rec["t_max"]), _parts(rec["parts"]), "", "")
            continue
        diff = rec["difference"] or {}
        paper = _s(rec["paper"], 3) if rec["paper"] is not None else "—"
        table.add_row(title + " printed", "(20)", _s(rec["t_max"]), _parts(rec["parts"]),
                      paper, _signed(diff.get("printed")))
        c = rec["consistent"]
        table.add_row(title + " consistent", "(20)", _s(c["t_max"]), _parts(c["parts"]),
                      paper, _signed(diff.get("consistent")))
    for title, msg in errors:
        table.add_row(title, "", "—", f"not applicable: {msg}", "", "")
    out.print(table)
    for rec in records:
        out.print(f"{rec['equation']} {SPECS[rec['bound']].title}: {rec['expression']}",
                  highlight=False, markup=False)
        if rec["bound"] == "theorem2":
            out.print(f"(20) consistent reading: {CONSISTENT}", highlight=False, markup=False)
        out.print(f"    at {_params_text(rec['parameters'])}", highlight=False, markup=False)
    if any(r["bound"] == "theorem2" and r["paper"] is None for r in records):
        out.print("(the paper's 4.881 s is stated for its own parameters only)",
                  highlight=False, markup=False)


def _signed(v: float | None) -> str:
    return "—" if v is None else f"{v:+.4f}"


# --------------------------------------------------------------------------------------------
# modes


def _bounds_mode(params, keys: list[str], as_json: bool, derived=frozenset()) -> None:
    records, errors = [], []
    for key in keys:
        try:
            records.append(bound_record(SPECS[key], params))
        except ValueError as exc:
            if len(keys) == 1:
                raise ValueError(_named(str(exc), derived)) from None
            errors.append((SPECS[key].title, str(exc)))
    if not records:
        raise ValueError("; ".join(dict.fromkeys(_named(msg, derived) for _, msg in errors)))
    if as_json:
        data = records[0] if len(keys) == 1 else {
            "bounds": records, "not_applicable": {t: m for t, m in errors}, "parameters": params}
        typer.echo(json.dumps(data, indent=2))
    else:
        _bounds_table(records, errors)


def _settle_mode(params, z0s: list[float], plot: Path | None, as_json: bool) -> None:
    args = (params["l1"], params["l2"], params["m1"], params["m2"])
    limits = {"theorem1_tmax": B.theorem1_tmax(*args), "lemma1_tmax": B.lemma1_tmax(*args),
              "lemma1_supremum": B.lemma1_settling_supremum(*args)}
    rows = [{"z0": z, "system6": B.theorem1_settling_time(z, *args),
             "system4": B.lemma1_settling_time(z, *args)} for z in z0s]
    if plot is not None:
        _write_plot(plot, args, z0s)
    if as_json:
        data = {"bound": "settling_time", "parameters": dict(zip(("l1", "l2", "m1", "m2"), args,
                                                                 strict=True)),
                "limits": limits, "settling_times": rows,
                "plot": str(plot) if plot is not None else None}
        typer.echo(json.dumps(data, indent=2))
        return
    if rows:
        table = Table(title="Exact settling time T(z0): system (6) vs system (4) (Remark 2)")
        for head in ("z0", "T(z0) of (6)", "T_max (7)", "(7) - T", "T(z0) of (4)",
                     "sup T of (4)", "T_max (5)"):
            table.add_column(head, justify="right")
        for r in rows:
            table.add_row(f"{r['z0']:.6g}", _s(r["system6"], 6), _s(limits["theorem1_tmax"], 6),
                          f"{limits['theorem1_tmax'] - r['system6']:.3g}", _s(r["system4"], 6),
                          _s(limits["lemma1_supremum"], 6), _s(limits["lemma1_tmax"], 6))
        out.print(table)
    out.print(f"at {_params_text(dict(zip(('l1', 'l2', 'm1', 'm2'), args, strict=True)))}; "
              "T(z0) increases strictly to T_max (7) for (6), and to its exact supremum "
              "(below (5)) for (4)", highlight=False, markup=False)
    if plot is not None:
        out.print(f"wrote {plot}", highlight=False, markup=False)


def _write_plot(path: Path, args, marks) -> None:
    from ffntsm_cli.report.bound_plots import settling_time_figure
    from ffntsm_cli.report.figures import FORMATS, save

    if path.suffix.lower().lstrip(".") not in FORMATS:
        raise ValueError(f"--plot {path}: the file name must end in "
                         f"{', '.join('.' + f for f in FORMATS)} (its format)")
    if not path.parent.is_dir():
        raise ValueError(f"--plot {path}: the directory {path.parent} does not exist")
    save(settling_time_figure(*args, marks=marks), path)


def _target_mode(params, key: str, reading: str, target: float, free: str | None,
                 as_json: bool) -> None:
    spec = SPECS[key]
    kw = _kwargs(spec, params, reading)
    aliases = dict(spec.aliases)
    if free is None:
        names = list(B.SPEED_GAINS[spec.fn.__name__])
    else:
        names = [aliases.get(n.strip(), n.strip()) for n in free.split(",") if n.strip()]
    design = B.design_gains(spec.fn, kw, names, target)
    achieved = spec.fn(**design)
    scale = design[names[0]] / kw[names[0]]
    numbers = {k: v for k, v in design.items() if k != "reading"}
    # Theorem 2's parameters are the proposed controller's fields: ready-made overrides
    overrides = ([f"controllers.0.{k}={numbers[k]!r}" for k in names] if key == "theorem2"
                 else [])
    if as_json:
        data = {"bound": key, "formula": achieved.formula, "equation": achieved.equation,
                "target": target, "t_max": achieved.t_max, "parts": dict(achieved.parts),
                "free": names, "scale": scale, "parameters": numbers}
        if key == "theorem2":
            data["reading"] = reading
            data["set"] = overrides
        typer.echo(json.dumps(data, indent=2))
        return
    table = Table(title=f"Gains for T_max = {target:g} s")
    for head in ("gain", "given", "designed"):
        table.add_column(head, justify="left" if head == "gain" else "right")
    for k, v in numbers.items():
        mark = " *" if k in names else ""
        table.add_row(k + mark, f"{kw[k]:.10g}", f"{v:.10g}")
    out.print(table)
    out.print(f"bound: {achieved.formula}", highlight=False, markup=False)
    out.print(f"* scaled together by {scale:.10g}; T_max = {achieved.t_max:.12g} s "
              f"({_parts(achieved.parts)})", highlight=False, markup=False)
    if overrides:
        out.print("for a proposed controller at controllers.0 of an experiment (ffntsm run "
                  "CONFIG ...):", highlight=False, markup=False)
        out.print("  " + " ".join(f"--set {o}" for o in overrides), highlight=False,
                  markup=False, soft_wrap=True)


def _config_mode(config: Path, overrides: list[str], run_dir: Path | None,
                 as_json: bool) -> None:
    from ffntsm_cli.app.config_bounds import config_bounds

    data = config_bounds(config, overrides, run_dir)
    if as_json:
        typer.echo(json.dumps(data, indent=2))
        return
    table = Table(title=f"{data['name']}: settling-time bound of every controller")
    for head, just in (("run", "left"), ("controller", "left"), ("bound", "left"),
                       ("T_max (s)", "right"), ("measured (s)", "right"),
                       ("exact T(x0) (s)", "right")):
        table.add_column(head, justify=just, overflow="fold")
    for e in data["controllers"]:
        what = e["formula"].split(":")[0] if e["formula"] else e["error"]
        if e["of"] == "plant":
            what = f"plant: {what}"
        table.add_row(e["label"], e["controller"], what, _s(e["t_max"]),
                      _s(e["measured_convergence_time"]), _s(e["exact_settling_time"]))
    out.print(table)
    if data["metrics"] is None:
        out.print(f"no run found ({data['run_dir']}/metrics.csv): `ffntsm run {data['config']}` "
                  "measures the settling times", highlight=False, markup=False)
    elif "joints" in data:  # n joints: each joint, and |e| (label all)
        out.print(f"measured: convergence_time_<joint> and convergence_time of "
                  f"{data['metrics']} ({data['mode']} of |e1_i| <= threshold, and of the "
                  f"{data['norm']} norm |e|)", highlight=False, markup=False)
    else:
        out.print(f"measured: convergence_time of {data['metrics']} ({data['mode']} of "
                  f"|e1| <= {data['threshold']:g})", highlight=False, markup=False)
    if "assumption" in data:
        out.print(f"bounds assume: {data['assumption']}", highlight=False, markup=False)
    if any(e["exact_settling_time"] is not None for e in data["controllers"]):
        out.print("exact T(x0): the plant's closed-form settling time to 0 from the initial "
                  "state (the measured time stops at the band)", highlight=False, markup=False)


# --------------------------------------------------------------------------------------------
# the command

def bound(
    config: Annotated[Path | None, typer.Argument(
        help="Experiment file: print the bound of each of its controllers.")] = None,
    alpha1: Annotated[str | None, typer.Option(help="alpha1 (default 1).")] = None,
    beta1: Annotated[str | None, typer.Option(help="beta1 (default 1).")] = None,
    alpha2: Annotated[str | None, typer.Option(help="alpha2 (default 1).")] = None,
    beta2: Annotated[str | None, typer.Option(help="beta2 (default 1).")] = None,
    m1: Annotated[str | None, typer.Option(help="m1 (default 9/5).")] = None,
    m2: Annotated[str | None, typer.Option(help="m2 (default 5/9).")] = None,
    n1: Annotated[str | None, typer.Option(help="n1 (default 9/5).")] = None,
    n2: Annotated[str | None, typer.Option(help="n2 (default 5/9).")] = None,
    l1: Annotated[str | None, typer.Option(help="l1 of (4)/(6) (default alpha1).")] = None,
    l2: Annotated[str | None, typer.Option(help="l2 of (4)/(6) (default beta1).")] = None,
    alpha: Annotated[str | None, typer.Option(help="Lemma 2: alpha (default alpha2).")] = None,
    beta: Annotated[str | None, typer.Option(help="Lemma 2: beta (default beta2).")] = None,
    gamma1: Annotated[str | None, typer.Option(help="Lemma 2: gamma1 (default n1).")] = None,
    gamma2: Annotated[str | None, typer.Option(help="Lemma 2: gamma2 (default n2).")] = None,
    k1bar: Annotated[str | None, typer.Option(help="Lemma 2: k1bar (default alpha1).")] = None,
    k2bar: Annotated[str | None, typer.Option(help="Lemma 2: k2bar (default beta1).")] = None,
    a1bar: Annotated[str | None, typer.Option(help="Lemma 2: a1bar (default m1).")] = None,
    a2bar: Annotated[str | None, typer.Option(help="Lemma 2: a2bar (default m2).")] = None,
    theorem: Annotated[int | None, typer.Option(min=1, max=2,
                                                help="Only Theorem 1 (7) or 2 (20).")] = None,
    lemma: Annotated[int | None, typer.Option(min=1, max=2,
                                              help="Only Lemma 1 (5) or 2 (15).")] = None,
    reading: Annotated[str | None, typer.Option(
        help="Reading of (20) for --target: printed (default) or consistent.")] = None,
    settle: Annotated[list[float] | None, typer.Option(
        help="Exact settling time T(z0) of (6) and (4) from this z0 (repeatable).")] = None,
    plot: Annotated[Path | None, typer.Option(
        help="Draw T(z0) of (6) and (4) for z0 in [1e-3, 1e6] against T_max (.png at 200 "
             "dpi, .pdf or .svg: the format follows the name).")] = None,
    target: Annotated[float | None, typer.Option(
        help="Find the gains whose T_max equals this (s).")] = None,
    free: Annotated[str | None, typer.Option(
        help="Gains to scale for --target, comma-separated (default: all speed gains).")] = None,
    set_: Annotated[list[str] | None, typer.Option(
        "--set", help="CONFIG override PATH=VALUE (repeatable).")] = None,
    run: Annotated[Path | None, typer.Option(
        "--run", help="CONFIG: run directory with metrics.csv (default: the config's).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Machine-readable output.")] = False,
) -> None:
    """Settling-time bounds (5), (7), (15), (20); exact T(z0); gains for a target time."""
    given = {"alpha1": alpha1, "beta1": beta1, "alpha2": alpha2, "beta2": beta2, "m1": m1,
             "m2": m2, "n1": n1, "n2": n2, "l1": l1, "l2": l2, "alpha": alpha, "beta": beta,
             "gamma1": gamma1, "gamma2": gamma2, "k1bar": k1bar, "k2bar": k2bar, "a1bar": a1bar,
             "a2bar": a2bar}
    try:
        if theorem is not None and lemma is not None:
            raise ValueError("choose one of --theorem and --lemma")
        if reading is not None and target is None:
            raise ValueError("--reading applies to --target only (the table shows both "
                             "readings of (20))")
        reading = "printed" if reading is None else reading
        if reading not in B.THEOREM2_READINGS:
            raise ValueError(f"--reading {reading!r}: must be one of "
                             f"{', '.join(B.THEOREM2_READINGS)}")
        key = (f"theorem{theorem}" if theorem is not None else
               f"lemma{lemma}" if lemma is not None else None)
        settle_mode = bool(settle) or plot is not None
        if config is not None:
            used = [f"--{k}" for k, v in given.items() if v is not None]
            used += [name for name, v in (("--theorem", theorem), ("--lemma", lemma),
                                          ("--settle", settle), ("--plot", plot),
                                          ("--target", target), ("--free", free))
                     if v is not None]
            if used:
                raise ValueError(f"CONFIG takes its parameters from the file (use --set "
                                 f"PATH=VALUE); it does not combine with {', '.join(used)}")
            _config_mode(config, list(set_ or []), run, as_json)
            return
        if set_ or run is not None:
            raise ValueError("--set and --run apply to CONFIG only")
        params = resolve_parameters(given)
        if target is not None:
            if settle_mode:
                raise ValueError("--target does not combine with --settle/--plot")
            _target_mode(params, key or "theorem2", reading, target, free, as_json)
        elif free is not None:
            raise ValueError("--free applies to --target only")
        elif settle_mode:
            if key is not None:
                raise ValueError("--settle/--plot concern systems (4) and (6): "
                                 "drop --theorem/--lemma")
            _settle_mode(params, list(settle or []), plot, as_json)
        else:
            derived = {k for k in ("l1", "l2", *LEMMA2_DEFAULTS) if given.get(k) is None}
            _bounds_mode(params, [key] if key else list(SPECS), as_json, derived)
    except FfntsmError as exc:
        fail(exc)
    except (ValueError, RuntimeError, OSError) as exc:
        fail(FfntsmError(str(exc)))
