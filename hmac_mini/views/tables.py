"""Tables a reader reads as tables: HTML in the book (a notebook), aligned text in a terminal.

Chapters call :func:`show_table` (rows and a header) or :func:`show_markdown` (a Markdown table
a study already wrote, e.g. Table I) instead of printing them: Jupyter Book shows printed text
as monospace output, which a wide table overflows.
"""

from __future__ import annotations

import html
from collections.abc import Sequence


def _in_notebook() -> bool:
    try:
        from IPython import get_ipython
    except ImportError:
        return False
    shell = get_ipython()
    return shell is not None and "IPKernelApp" in getattr(shell, "config", {})


def _cell(value, floatfmt: str) -> str:
    if isinstance(value, float):
        return format(value, floatfmt)
    return str(value)


def table_html(rows: Sequence[Sequence], header: Sequence[str], floatfmt: str = ".3g",
               caption: str | None = None) -> str:
    """An HTML ``<table>`` of ``rows`` under ``header``; floats formatted with ``floatfmt``."""
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(_cell(v, floatfmt))}</td>" for v in row) + "</tr>"
        for row in rows)
    cap = f"<caption>{html.escape(caption)}</caption>" if caption else ""
    return (f'<div class="hmac-table"><table class="table">{cap}<thead><tr>{head}</tr></thead>'
            f"<tbody>{body}</tbody></table></div>")


def table_text(rows: Sequence[Sequence], header: Sequence[str], floatfmt: str = ".3g") -> str:
    """The same table as aligned plain text (columns padded to their widest cell)."""
    cells = [[str(h) for h in header]] + [[_cell(v, floatfmt) for v in row] for row in rows]
    widths = [max(len(r[i]) for r in cells if i < len(r)) for i in range(len(header))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def show_table(rows: Sequence[Sequence], header: Sequence[str], floatfmt: str = ".3g",
               caption: str | None = None) -> None:
    """Display a table: an HTML table in a notebook, aligned text when run as a script."""
    if len(header) == 0 or any(len(row) != len(header) for row in rows):
        raise ValueError("every row needs one value per header column")
    if _in_notebook():
        from IPython.display import HTML, display

        display(HTML(table_html(rows, header, floatfmt, caption)))
    else:
        if caption:
            print(caption)
        print(table_text(rows, header, floatfmt))


def show_markdown(text: str) -> None:
    """Display Markdown (e.g. a Markdown table): rendered in a notebook, printed in a script."""
    if _in_notebook():
        from IPython.display import Markdown, display

        display(Markdown(text))
    else:
        print(text)
