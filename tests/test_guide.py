"""The guide names every variable a run file or cube holds (docs/guide/outputs.md)."""
from pathlib import Path

import pytest

from sweepib.analysis.summary import OUTPUT_VARIABLES, SUMMARY_VARIABLES
from sweepib.study.cube import CUBE_ATTRS, OPTIONAL_CUBE_ATTRS
from sweepib.mechanisms import MECHANISMS

OUTPUTS = Path(__file__).resolve().parents[1] / "docs" / "guide" / "outputs.md"
NAMES = sorted({*OUTPUT_VARIABLES, *SUMMARY_VARIABLES, *CUBE_ATTRS, *OPTIONAL_CUBE_ATTRS,
                *(name for m in MECHANISMS.values() for name in m.variables)})


@pytest.mark.parametrize("name", NAMES)
def test_outputs_page_names_every_variable(name):
    assert f"`{name}`" in OUTPUTS.read_text(), f"docs/guide/outputs.md does not describe {name}"
