"""Generated blocks of the result pages (docs/results/*.md): `<!-- NAME -->` ... `<!-- /NAME -->`.

A results page is prose written by hand around tables that a command makes. Each such table sits between an
opening and a closing comment that name it (`fair:pipeline`, `heldout:2`, `partner_check`, ...). The command that
makes a table refills its block when given `--page PATH` and leaves everything else on the page as it was. A block
that the page lacks is reported and never added: where a table goes is the prose's decision.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable
from pathlib import Path


def seeds_text(first: int, count: int) -> str:
    """The seeds of `count` games from `first`, as a page says them.

    Examples:
        >>> seeds_text(900, 5), seeds_text(900, 1)
        ('seeds 900–904', 'seed 900')
    """
    return f"seed {first}" if count == 1 else f"seeds {first}–{first + count - 1}"


def refill(text: str, blocks: dict[str, str]) -> tuple[str, list[str], list[str]]:
    r"""`text` with each block `<!-- name -->` ... `<!-- /name -->` of `blocks` holding its new content.

    Returns the new text, the blocks refilled and the names of `blocks` that the text has no block for.

    Examples:
        >>> refill("a\n<!-- fair:pl -->\nold\n<!-- /fair:pl -->\nb", {"fair:pl": "new\n", "fair:fc": "x\n"})
        ('a\n<!-- fair:pl -->\nnew\n<!-- /fair:pl -->\nb', ['fair:pl'], ['fair:fc'])
    """
    done: list[str] = []
    missing: list[str] = []
    for name, content in blocks.items():
        pattern = re.compile(rf"(<!-- {re.escape(name)} -->\n).*?(<!-- /{re.escape(name)} -->)", re.S)
        text, count = pattern.subn(_between(content), text)
        (done if count else missing).append(name)
    return text, done, missing


def _between(content: str) -> Callable[[re.Match[str]], str]:
    """The replacement of one block's match: its opening line, `content`, its closing line."""
    return lambda match: match.group(1) + content + match.group(2)


def page_problem(page: str | Path) -> str | None:
    """What is wrong with a `--page` option before any work is done: None when it is unset or names a file."""
    return f"--page {page}: no such file" if str(page) and not Path(page).is_file() else None


def refill_page(page: Path, blocks: dict[str, str]) -> list[str]:
    """Refill `page`'s blocks in place and say so on stderr; returns the names it has no block for.

    Raises:
        FileNotFoundError: `page` does not exist (nothing is written).
    """
    problem = page_problem(page)
    if problem:
        raise FileNotFoundError(problem)
    text, done, missing = refill(page.read_text(), {name: content.strip("\n") + "\n" for name, content in
                                                    blocks.items()})
    page.write_text(text)
    sys.stderr.write(f"{page}: refilled {', '.join(done) or 'no block'}\n")
    for name in missing:
        sys.stderr.write(f"{page}: no <!-- {name} --> ... <!-- /{name} --> block; add one where its table "
                         "belongs\n")
    return missing
