"""The Delta-flume tension riser (experiments/delta_flume/case.py) against its measured
still-water natural frequencies and the dominant cross-flow modes of two blind-trial cases
(docs/references.md#delta-flume-riser; docs/viv.md "Against a flexible-riser experiment").

Independent data: the measurements, second-hand as that entry says. The model reaches
-0.7 % to +3.9 % over modes 1-7 at 813 N; the 5 % bound leaves room for the uncertainty of
the measured tension and of the riser's properties, which the source does not state.
"""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments" / "delta_flume"))

from case import CASES, STILL_WATER, predict_case, transverse_frequencies  # noqa: E402

pytestmark = pytest.mark.slow


def test_still_water_frequencies_at_813_n_against_the_measured():
    measured = STILL_WATER[813.0]
    found = transverse_frequencies(0.0, 813.0)
    for n, f in enumerate(measured, start=1):
        assert found[n] == pytest.approx(f, rel=0.05), f"mode {n}"


@pytest.mark.parametrize("case", [0, 4], ids=["U0.16", "U0.54"])
def test_the_dominant_cross_flow_mode_is_the_measured_one(case):
    speed, tension, mode, _ = CASES[case]
    out = predict_case(speed, tension)
    assert out["top_tension"] == pytest.approx(tension, rel=1e-6)
    assert out["mode"] == mode
