"""``pneuma experiment``: run one of the seeds' experiments in simulation and compare."""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path
from typing import Any

from pneuma.robot.cli.common import ProgressBar
from pneuma.robot.errors import ParameterError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", nargs="?", help="experiment name (see --list)")
    p.add_argument("--list", action="store_true", help="list the experiments and their parameters")
    p.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a parameter (repeatable)"
    )
    p.add_argument(
        "--draws",
        metavar="LIST",
        help="run on each of these mismatch draws (e.g. 0-4 or 0,3,7) and print the metrics per draw "
        "with their spread; --json then holds every draw",
    )
    p.add_argument("--json", metavar="PATH", type=Path, help="write the result as JSON")
    p.add_argument("--plot", metavar="PATH.png", type=Path, help="write a plot of the run")
    p.add_argument(
        "--report",
        metavar="DIR",
        type=Path,
        help="write DIR/<experiment>.html: the metrics beside the paper's, and the plot",
    )


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.3g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, dict):
        return ", ".join(f"{k}: {_fmt(x)}" for k, x in v.items())
    return str(v)


def print_table(rows: tuple[dict[str, Any], ...]) -> None:
    """Rows of the same keys as columns, each as wide as its widest cell."""
    keys = list(rows[0])
    cells = [keys, *([_fmt(r[k]) for k in keys] for r in rows)]
    widths = [max(len(c[i]) for c in cells) for i in range(len(keys))]
    print()
    for c in cells:
        print(
            "  ".join(x.rjust(w) if i else x.ljust(w) for i, (x, w) in enumerate(zip(c, widths, strict=True)))
        )


def run(args: argparse.Namespace) -> int:
    from pneuma.robot.experiments.registry import EXPERIMENTS
    from pneuma.robot.experiments.spec import parse_sets

    if args.list:
        for e in EXPERIMENTS.values():
            print(f"{e.name:<20} {e.summary} ({e.seed_ref})")
            for k, prm in e.params.items():
                print(f"    {prm.describe(k)}")
        return 0
    if not args.name:
        raise ParameterError("name an experiment, or --list them; experiments: " + ", ".join(EXPERIMENTS))
    if args.name not in EXPERIMENTS:
        raise ParameterError(f"unknown experiment {args.name!r}; experiments: " + ", ".join(EXPERIMENTS))
    exp = EXPERIMENTS[args.name]
    sets = parse_sets(args.set)
    params = exp.resolve(sets)
    if args.report is not None and not args.report.is_dir():
        raise ParameterError(f"--report {args.report}: no such directory")
    if args.draws is not None:
        return _run_draws(exp, sets, parse_draws(args.draws), args)
    outcome = exp.run(params, ProgressBar(exp.name))
    print(f"\n{exp.name} ({exp.seed_ref}): {exp.summary}")
    print("params: " + ", ".join(f"{k}={v:g}" for k, v in params.items()))
    print(f"\n{'metric':<26} {'Pneuma':>14} {'paper':>14}")
    for k, v in outcome.metrics.items():
        paper = _fmt(exp.paper[k]) if k in exp.paper else "-"
        print(f"{k:<26} {_fmt(v):>14} {paper:>14}")
    if outcome.table:
        print_table(outcome.table)
    if args.json:
        doc = {"experiment": exp.name, "params": params, "metrics": outcome.metrics, "paper": dict(exp.paper)}
        if outcome.table:
            doc["table"] = list(outcome.table)
        args.json.write_text(json.dumps(doc, indent=2) + "\n")
        print(f"\nwrote {args.json}")
    if args.plot:
        from pneuma.robot.experiments.plot import plot_outcome

        plot_outcome(exp, outcome, args.plot)
        print(f"wrote {args.plot}")
    if args.report:
        from pneuma.robot.recording.report import experiment_report

        page = args.report / f"{exp.name}.html"
        page.write_text(experiment_report(exp, params, outcome), encoding="utf-8")
        print(f"wrote {page}")
    return 0


MAX_DRAWS = 50


def parse_draws(text: str) -> list[int]:
    """``"0-4"`` -> [0, 1, 2, 3, 4]; ``"0,3,7"`` -> [0, 3, 7]; refused with the forms it takes."""
    form = "a range A-B or a list A,B,C of mismatch draws (integers from 0)"
    out: list[int] = []
    try:
        for part in text.split(","):
            lo, sep, hi = part.strip().partition("-")
            a = int(lo)
            b = int(hi) if sep else a
            if a < 0 or b < a:
                raise ValueError
            out.extend(range(a, b + 1))
    except ValueError:
        raise ParameterError(f"--draws {text!r}: expected {form}") from None
    if len(out) > MAX_DRAWS:
        raise ParameterError(f"--draws {text!r}: {len(out)} draws, at most {MAX_DRAWS}")
    return sorted(set(out))


def _run_draws(exp: Any, sets: dict[str, str], draws: list[int], args: argparse.Namespace) -> int:
    """The experiment on each draw: a table of its numeric metrics per draw, their median and range."""
    if "mismatch_seed" not in exp.params:
        raise ParameterError(f"{exp.name} has no mismatch draw to vary (no mismatch_seed parameter)")
    if "mismatch_seed" in sets:
        raise ParameterError("--draws and --set mismatch_seed=N both choose the draw: give one")
    if args.plot or args.report:
        raise ParameterError("--plot and --report show one run: give them without --draws")
    runs: dict[int, dict[str, Any]] = {}
    for d in draws:
        params = exp.resolve({**sets, "mismatch_seed": str(d)})
        runs[d] = exp.run(params, ProgressBar(f"{exp.name} draw {d}")).metrics
    print(f"\n{exp.name} ({exp.seed_ref}): {exp.summary}")
    print("params: " + ", ".join(f"{k}={v:g}" for k, v in params.items() if k != "mismatch_seed"))
    names = [k for k, v in runs[draws[0]].items() if isinstance(v, int | float) and not isinstance(v, bool)]
    w = max([26, *(len(k) + 1 for k in names)])
    head = "".join(f"{f'draw {d}':>10}" for d in draws)
    print(f"\n{'metric':<{w}}{head}{'median':>10}{'range':>20}{'paper':>10}")
    for k in names:
        vals = [float(runs[d][k]) for d in draws]
        cells = "".join(f"{_fmt(v):>10}" for v in vals)
        spread = f"{_fmt(min(vals))} .. {_fmt(max(vals))}"
        paper = _fmt(exp.paper[k]) if k in exp.paper else "-"
        print(f"{k:<{w}}{cells}{_fmt(float(statistics.median(vals))):>10}{spread:>20}{paper:>10}")
    others = [k for k in runs[draws[0]] if k not in names]
    for k in others:
        print(f"{k}: " + "; ".join(f"draw {d}: {_fmt(runs[d][k])}" for d in draws))
    if args.json:
        doc = {
            "experiment": exp.name,
            "params": {k: v for k, v in params.items() if k != "mismatch_seed"},
            "draws": {str(d): runs[d] for d in draws},
            "paper": dict(exp.paper),
        }
        args.json.write_text(json.dumps(doc, indent=2) + "\n")
        print(f"\nwrote {args.json}")
    return 0
