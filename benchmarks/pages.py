"""The benchmarks' pages: generated tables above an end marker, hand-written findings below it."""
import math
from pathlib import Path

CROPPED_LY = 3.125e-4   # the presets' box, 5e-4 x 3.125e-4 m (grid.ny = 5/8 grid.nx, same h)


def write_page(page: Path, tables: str, marker: str) -> None:
    """Write ``tables`` then ``marker`` to ``page``, keeping whatever the page
    already had below its marker (a new page ends with the marker)."""
    page = Path(page)
    old = page.read_text() if page.exists() else ""
    page.write_text(tables + marker + (old.split(marker, 1)[1] if marker in old else "\n"))


def fmt(x, f="{:.3g}") -> str:
    """A table cell: ``x`` formatted, or "–" where there is no number (None, NaN)."""
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f.format(x)
