"""Resume with in-line VIV and the mode-tuned response lift model: a run interrupted after
a chunk and resumed writes the file of the uninterrupted run bit for bit. The in-line VIV
states (``State.inline``) and the lift model's component states (``State.lift``) are in
the checkpoint; the component frequencies are computed again from the statics."""

import pytest
from test_kill_resume import assert_same_file

from vivjax import _pipeline as pipeline
from vivjax._io.config import load_config

from cases import tensioned_beam

RUN = """
[simulation]
solver = "verlet"
duration = 0.6
output_interval = 0.05
chunk_outputs = 2
[hydrodynamics]
drag_normal = 1.0
added_mass_normal = 1.0
lift = 0.4
strouhal = 0.2
[hydrodynamics.lift_model]
model = "response"
seed = 2
{components}
[hydrodynamics.inline]
model = "response"
"""


def beam_in_cross_current(components: str) -> str:
    """The pinned-pinned tensioned beam of tests/cases.py in water, a uniform 0.5 m/s
    current across it (along +y; the beam lies along x)."""
    text = tensioned_beam(6, extra=RUN.format(components=components))
    return text.replace("water_density = 0.0", "water_density = 1025.0").replace(
        'profile = "none"', 'profile = "uniform"\nsurface_speed = 0.5\nheading_deg = 90.0'
    )


@pytest.mark.parametrize(
    "components", ["", 'components = "modes"\nmodes = 2'], ids=["single", "modes"]
)
@pytest.mark.slow  # 70 to 100 s each: three runs, the statics and the modes compiled
def test_interrupted_run_with_inline_viv_resumes_to_the_uninterrupted_file(tmp_path, components):
    cfg = tmp_path / "beam.toml"
    cfg.write_text(beam_in_cross_current(components))
    config = load_config(cfg)
    whole = tmp_path / "whole.h5"
    outcome, _ = pipeline.run_dynamics(config, whole, progress=False)
    assert outcome.model.inline is not None
    cut = tmp_path / "cut.h5"
    chunks = {"n": 0}

    def stop_after_two():
        chunks["n"] += 1
        return chunks["n"] == 2

    with pytest.raises(pipeline.RunInterrupted):
        pipeline.run_dynamics(config, cut, progress=False, stop=stop_after_two)
    assert (tmp_path / "cut.h5.partial.d").is_dir()
    _, summary = pipeline.run_dynamics(config, cut, progress=False, resume=True)
    assert "resumed at t = 0.2 s" in summary
    assert_same_file(whole, cut)
