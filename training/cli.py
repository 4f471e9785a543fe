"""The trainers' command lines end a bad flag or a missing run with one line on stderr, not a traceback.

    if __name__ == "__main__":
        sys.exit(run_cli(lambda: train(tyro.cli(BestResponseConfig))))

A trainer checks its flags and inputs before it trains and raises `ValueError`, `FileNotFoundError` or
`UnknownLayout` with a message that names the problem; `run_cli` prints that message as `error: ...` and returns
exit status 2, as the evaluation CLIs do. Set `IBTS_TRACEBACK=1` to get the traceback instead (for an error
raised mid-training, where the message alone may not say where).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable

from overcooked.layouts import UnknownLayout

USAGE_ERROR = 2


def run_cli(command: Callable[[], object]) -> int:
    """Run `command`; an input error becomes `error: <message>` on stderr and exit status 2.

    Otherwise an int the command returns is its exit status (a `main`), and anything else means 0.
    """
    try:
        result = command()
    except (ValueError, FileNotFoundError, UnknownLayout) as error:
        if os.environ.get("IBTS_TRACEBACK"):
            raise
        said = f"{error.strerror}: {error.filename}" if isinstance(error, OSError) and error.filename else error.args[0]
        sys.stderr.write(f"error: {said} (IBTS_TRACEBACK=1 shows where)\n")
        return USAGE_ERROR
    return result if isinstance(result, int) else 0
