"""Text in the viser panel that never changes its height: what is below it stays where it was.

A markdown element is as tall as its text wraps: a status line that grows by a word, a fault or a
longer reason moved every control under it while a page tried to click one. A :class:`FixedText` is
``lines`` lines high whatever it says (viser's HTML element, sized by its own style; the page's CSP
allows inline styles), each line cut with an ellipsis instead of wrapping, and it is sent to the page
only when its text changed.
"""

from __future__ import annotations

import html

import viser

LINE_HEIGHT_EM = 1.45


def escape(text: object) -> str:
    """Robot- or user-given text, shown as text."""
    return html.escape(str(text), quote=False)


class FixedText:
    def __init__(self, gui: viser.GuiApi, lines: int, order: float | None = None) -> None:
        self.lines = lines
        self._html = ""
        self.handle = gui.add_html(self._wrap([]), order=order)

    def _wrap(self, rows: list[str]) -> str:
        rows = (rows + [""] * self.lines)[: self.lines]
        style = (
            f"height:{self.lines * LINE_HEIGHT_EM:.2f}em;line-height:{LINE_HEIGHT_EM}em;overflow:hidden;"
            "white-space:nowrap;text-overflow:ellipsis;margin:0 0 0.5em 0;padding:0 0.75em;font-size:0.875rem"
        )
        body = "<br>".join(r or "&nbsp;" for r in rows)
        return f'<p style="{style}">{body}</p>'

    def set(self, *rows: str) -> bool:
        """Show ``rows`` (HTML, one per line; dynamic parts through :func:`escape`); True if it changed."""
        content = self._wrap(list(rows))
        if content == self._html:
            return False
        self._html = content
        self.handle.content = content
        return True

    @property
    def text(self) -> str:
        """The shown HTML (for tests and dedup)."""
        return self._html
