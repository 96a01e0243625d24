"""Config validation: every mistake gives one line naming the key; YAML equals TOML."""

import subprocess
import sys

import pytest
import yaml

from vivjax._io.build import build_model
from vivjax._io.config import ConfigError, parse_config, schema_markdown
from vivjax.cli import main

from cases import catenary

BASE = catenary(10)

BAD = {
    "missing key": (BASE.replace("length = 130.0\n", ""), "riser.length"),
    "unknown key": (BASE.replace("segments = 10", "segments = 10\nlenght = 3.0"), "riser.lenght"),
    "negative size": (
        BASE.replace("outer_diameter = 0.1", "outer_diameter = -0.1"),
        "riser.outer_diameter",
    ),
    "inner not below outer": (BASE + "", "riser.inner_diameter"),
    "end below seabed": (
        BASE.replace("[0.0, 0.0, -100.0]", "[0.0, 0.0, -6000.0]"),
        "riser.bottom.position",
    ),
    "zero segments": (BASE.replace("segments = 10", "segments = 0"), "riser.segments"),
    "bad choice": (
        BASE.replace('profile = "none"', 'profile = "sheared"'),
        "environment.current.profile",
    ),
    "wrong type": (BASE.replace("segments = 10", 'segments = "ten"'), "riser.segments"),
    "node out of range": (
        BASE + "[[riser.point_loads]]\nnode = 11\nforce = [0.0, 0.0, 1.0]\n",
        "riser.point_loads.0.node",
    ),
    "unknown table": (
        BASE + '[hydrodynamics]\ndrag_normal = "no_such_table"\n',
        "hydrodynamics.drag_normal",
    ),
    "imex on a cable": (
        BASE.replace("segments = 10", "segments = 10\ntension_only = true")
        + '[simulation]\nsolver = "imex"\n',
        "simulation.solver",
    ),
    "negative step": (
        BASE + '[simulation]\nsolver = "verlet"\ntime_step = -0.01\n',
        "simulation.time_step",
    ),
}
BAD["inner not below outer"] = (
    BASE.replace("outer_diameter = 0.1", "outer_diameter = 0.1\ninner_diameter = 0.2"),
    "riser.inner_diameter",
)


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_config_names_the_key(case, tmp_path, capsys):
    text, key = BAD[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert key in err
    assert len(err.splitlines()) == 1
    assert "Traceback" not in err


def test_no_traceback_from_the_command(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(BAD["unknown key"][0])
    p = subprocess.run(
        [sys.executable, "-m", "vivjax.cli", "check", str(path)], capture_output=True, text=True
    )
    assert p.returncode == 2
    assert "riser.lenght" in p.stderr and "did you mean 'length'" in p.stderr
    assert "Traceback" not in p.stderr + p.stdout


def test_missing_file_and_bad_suffix(tmp_path, capsys):
    assert main(["check", str(tmp_path / "nope.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err
    p = tmp_path / "x.json"
    p.write_text("{}")
    assert main(["check", str(p)]) == 2


def test_yaml_is_the_same_schema():
    import tomllib

    data = tomllib.loads(BASE)
    a = parse_config(BASE)
    b = parse_config(yaml.safe_dump(data), "yaml")
    assert a.data == b.data
    ma, _ = build_model(a)
    mb, _ = build_model(b)
    assert float(ma.section.axial_stiffness[0]) == float(mb.section.axial_stiffness[0])


def test_defaults_and_reference():
    cfg = parse_config(BASE)
    assert cfg.data["environment"]["kinematic_viscosity"] == 1.0e-6
    assert cfg.data["simulation"]["solver"] == "dopri5"
    table = schema_markdown()
    assert "`riser.outer_diameter`" in table and "`simulation.rtol`" in table


def test_config_error_is_a_value_error():
    with pytest.raises(ConfigError):
        parse_config("[riser]\nlength = -1.0\n")


def test_config_reference_is_current():
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "config.md").read_text()
    assert doc.endswith(schema_markdown()), "regenerate docs/config.md from schema_markdown()"


def test_calibration_key_tables_are_current():
    """docs/calibration.md's key tables: the calibration schema without the parameter
    table (its own section), and synth's without `synth.hydrodynamics` (the model's)."""
    from pathlib import Path

    from vivjax._io.schema import schema_markdown as markdown
    from vivjax.calibration import _config as calibration_config
    from vivjax.calibration import _synth as synth

    def without(table, prefix):
        rows = [r for r in table.splitlines() if not r.startswith(f"| `{prefix}")]
        return "\n".join(rows) + "\n"

    doc = (Path(__file__).resolve().parents[1] / "docs" / "calibration.md").read_text()
    for table in (
        without(markdown(calibration_config.SCHEMA), "calibration.parameters."),
        markdown(calibration_config.PARAMETER_SCHEMA, "calibration.parameters.<key>."),
        without(markdown(synth.SCHEMA["synth"], "synth."), "synth.hydrodynamics."),
    ):
        assert table in doc, "regenerate the key tables of docs/calibration.md"


def test_cli_xla_flags_keep_the_users_own():
    from vivjax.cli import xla_flags

    assert xla_flags("", "0.10.2") == "--xla_cpu_experimental_ynn_fusion_type="
    assert (
        xla_flags("--xla_force_host_platform_device_count=2", "0.10.2")
        == "--xla_force_host_platform_device_count=2 --xla_cpu_experimental_ynn_fusion_type="
    )
    own = "--xla_cpu_experimental_ynn_fusion_type=default"
    assert xla_flags(own, "0.10.2") == own
    # a jaxlib it was not measured on may not know the flag: leave XLA_FLAGS alone
    assert xla_flags("", "0.11.0") == ""


def test_the_yaml_example_is_the_toml_example():
    from pathlib import Path

    from vivjax._io.config import load_config

    here = Path(__file__).resolve().parents[1] / "experiments" / "scr_3000m"
    assert load_config(here / "riser.yaml").data == load_config(here / "riser.toml").data
