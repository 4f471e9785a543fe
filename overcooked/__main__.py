"""Command line: `python -m overcooked check-trace FILE...` and `python -m overcooked show LAYOUT`."""

from __future__ import annotations

import argparse
import sys

from overcooked.layouts import LAYOUTS, LayoutError
from overcooked.render import render_text
from overcooked.rules import UnsupportedRulesError
from overcooked.state import reset
from overcooked.trace import TraceFormatError, check_trace, read_trace


def _check(paths: list[str], single: bool) -> int:
    failed = 0
    for path in paths:
        try:
            trace = read_trace(path)
            mismatch = check_trace(trace, batched=not single)
        except (OSError, TraceFormatError, LayoutError, UnsupportedRulesError, KeyError) as error:
            print(f"{path}: cannot replay: {error}", file=sys.stderr)
            failed += 1
            continue
        if mismatch:
            print(f"MISMATCH {mismatch}")
            failed += 1
        else:
            steps = sum(len(e.steps) for e in trace.episodes)
            print(f"ok {path}: {len(trace.episodes)} episodes, {steps} steps, {trace.layout.n_agents} agents")
    return 1 if failed else 0


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = argparse.ArgumentParser(prog="python -m overcooked", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    check = commands.add_parser("check-trace", help="replay reference traces and compare every step")
    check.add_argument("files", nargs="+", help="trace files (.jsonl or .jsonl.gz)")
    check.add_argument("--single", action="store_true", help="step one game at a time instead of batched")
    show = commands.add_parser("show", help="print a shipped layout and its description")
    show.add_argument("layout", choices=sorted(LAYOUTS))
    commands.add_parser("layouts", help="list the shipped layouts")
    args = parser.parse_args(argv)
    if args.command == "check-trace":
        return _check(args.files, args.single)
    if args.command == "show":
        layout = LAYOUTS[args.layout]
        print(f"{layout.name} ({layout.n_agents} agents): {layout.description}")
        print(render_text(layout, reset(layout, 1)))
        return 0
    for layout in LAYOUTS.values():
        print(f"{layout.name:26} {layout.n_agents} agents  {layout.width}x{layout.height}  {layout.description}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
