"""``pneuma experiment``: run one of the seeds' experiments in simulation and compare."""

from __future__ import annotations

import argparse
import json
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
    params = exp.resolve(parse_sets(args.set))
    if args.report is not None and not args.report.is_dir():
        raise ParameterError(f"--report {args.report}: no such directory")
    outcome = exp.run(params, ProgressBar(exp.name))
    print(f"\n{exp.name} ({exp.seed_ref}): {exp.summary}")
    print("params: " + ", ".join(f"{k}={v:g}" for k, v in params.items()))
    print(f"\n{'metric':<26} {'Pneuma':>14} {'paper':>14}")
    for k, v in outcome.metrics.items():
        paper = _fmt(exp.paper[k]) if k in exp.paper else "-"
        print(f"{k:<26} {_fmt(v):>14} {paper:>14}")
    if args.json:
        doc = {"experiment": exp.name, "params": params, "metrics": outcome.metrics, "paper": dict(exp.paper)}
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
