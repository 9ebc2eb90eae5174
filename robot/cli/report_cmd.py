"""``pneuma report``: one self-contained HTML report of a recording (plots inline, no external assets)."""

from __future__ import annotations

import argparse
from pathlib import Path

from pneuma.robot.errors import ParameterError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE.mcap", type=Path, help="a recording (pneuma record)")
    p.add_argument(
        "--out", metavar="REPORT.html", type=Path, help="where to write it (default: FILE with .html)"
    )


def run(args: argparse.Namespace) -> int:
    from pneuma.robot.recording.report import write_report
    from pneuma.robot.recording.writer import RecordingError

    out = args.out if args.out is not None else args.file.with_suffix(".html")
    if not out.parent.is_dir():
        raise ParameterError(f"--out {out}: no such directory {out.parent}")
    if out.resolve() == args.file.resolve():
        raise ParameterError(f"--out {out} is the recording itself")
    try:
        path = write_report(args.file, out)
    except RecordingError as exc:
        raise ParameterError(str(exc)) from None
    print(f"wrote {path}")
    return 0
