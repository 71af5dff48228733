"""Screen captures of the running app: SVG (Textual's) and plain text."""

import io

from rich.console import Console

__all__ = ["screen_text", "save_captures"]


def screen_text(app):
    """The current screen as plain text, one line per terminal row (no styles)."""
    width, height = app.size
    console = Console(width=width, height=height, file=io.StringIO(), force_terminal=True,
                      color_system="truecolor", record=True, legacy_windows=False,
                      safe_box=False)
    update = app.screen._compositor.render_update(full=True,
                                                  screen_stack=app._background_screens)
    console.print(update)
    text = console.export_text(styles=False)
    return "\n".join(line.rstrip() for line in text.splitlines()).rstrip() + "\n"


def save_captures(app, stem):
    """Write ``STEM.svg`` and ``STEM.txt``; returns both paths."""
    svg, txt = f"{stem}.svg", f"{stem}.txt"
    with open(svg, "w", encoding="utf-8") as f:
        f.write(app.export_screenshot())
    with open(txt, "w", encoding="utf-8") as f:
        f.write(screen_text(app))
    return svg, txt
