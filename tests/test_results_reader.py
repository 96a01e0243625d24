"""``vivjax.read_result``: the typed reader of result files against the HDF5 file itself
(every dataset and its units), the config's format stored beside its text (TOML and YAML),
reading part of a run, the refusals of files that are not results; the description of a
YAML config in the figures of ``vivjax plot`` and the model ``vivjax post`` rebuilds."""

import shutil
import tomllib

import h5py
import numpy as np
import pytest
import yaml

import vivjax
from vivjax._io.files import IncompleteResultError
from vivjax._io.results_file import QUANTITIES, ResultWriter, dataset_path, write_static_file
from vivjax._io.schema import ConfigError

from cases import tensioned_beam

SHORT_RUN = """
[simulation]
solver = "verlet"
duration = 0.5
output_interval = 0.05
chunk_outputs = 4
"""

DESCRIPTION = "a tensioned beam, configured in YAML"
NODES, NT = 7, 10


def _yaml_config() -> str:
    data = tomllib.loads(tensioned_beam(NODES - 1, SHORT_RUN))
    data["description"] = DESCRIPTION
    return yaml.safe_dump(data, sort_keys=False)


def _arc():
    s = np.linspace(0.0, 13.0, NODES)
    return {"nodes": s, "segments": 0.5 * (s[1:] + s[:-1]), "joints": s[1:-1]}


def _fields(rng, lead=()):
    """Values of every quantity (a leading time axis ``lead``) with the layout's shapes."""
    per = {"nodes": NODES, "segments": NODES - 1, "joints": NODES - 2}
    out = {}
    for key, (_, _, _, along) in QUANTITIES.items():
        shape = lead + ((per[along],) if along else ()) + ((3,) if along in ("nodes", None) else ())
        out[key] = rng.normal(size=shape)
    return out


class _Modes:
    frequency = np.array([0.76, 0.76, 1.47])
    damping_ratio = np.array([0.0, 0.0, 0.01])
    shape = np.random.default_rng(3).normal(size=(3, NODES, 3))


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A dynamic result of a YAML config, written chunk by chunk with its checkpoint, and a
    statics + modes file of the TOML twin (both with the writers of vivjax run)."""
    d = tmp_path_factory.mktemp("reader")
    yaml_text = _yaml_config()
    toml_text = 'description = "toml beam"\n' + tensioned_beam(NODES - 1, SHORT_RUN)
    (d / "beam.yaml").write_text(yaml_text)
    (d / "beam.toml").write_text(toml_text)
    rng = np.random.default_rng(0)
    run, modes = d / "run.h5", d / "modes.h5"
    arc = _arc()
    with ResultWriter(
        run, yaml_text, arc, _fields(rng), total_outputs=NT, config_format="yaml"
    ) as w:
        for k in range(0, NT, 4):
            t = 0.05 * np.arange(k + 1, min(k + 4, NT) + 1)
            state = tuple(rng.normal(size=(NODES, 3)) for _ in range(3))
            w.append(t, _fields(rng, (t.size,)), state, attrs={"solver_steps": 52 * (k + 4)})
    write_static_file(modes, toml_text, arc, _fields(rng), _Modes())
    return d, run, modes


def _all_datasets(path):
    """Every dataset of a file: path -> (values, units)."""
    out = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            out[name] = (obj[()], obj.attrs.get("units"))

    with h5py.File(path) as f:
        f.visititems(visit)
    return out


def test_a_run_reads_as_the_hdf5_file_holds_it(files):
    _, run, _ = files
    r = vivjax.read_result(run)
    stored = _all_datasets(run)
    np.testing.assert_array_equal(r.time, stored["time"][0])
    assert r.time.size == 10 and r.outputs == 10 and r.first_output == 0
    for key in QUANTITIES:
        for static, group in ((False, r.dynamic), (True, r.static)):
            name = dataset_path(key, static)
            np.testing.assert_array_equal(getattr(group, key), stored[name][0], err_msg=name)
            assert r.units[name] == stored[name][1], name
    for g in ("nodes", "segments", "joints"):
        np.testing.assert_array_equal(getattr(r.arc_length, g), stored[f"{g}/arc_length"][0])
        assert r.units[f"{g}/arc_length"] == "m"
    # every dataset read carries its units, and they are the SI units of the layout
    assert r.units["time"] == "s" and r.units["nodes/velocity"] == "m/s"
    assert r.units["joints/bending_moment"] == "N m" and r.units["reactions/top"] == "N"
    assert all(r.units.values())
    ck = r.checkpoint
    np.testing.assert_array_equal(ck.position, stored["checkpoint/position"][0])
    assert ck.outputs == 10 and ck.time == pytest.approx(0.5) and ck.solver_steps == 52 * 12
    assert r.modes is None and r.incomplete is None and r.inputs == {}
    with h5py.File(run) as f:
        assert r.config == f.attrs["config"] and r.vivjax_version == f.attrs["vivjax_version"]


def test_the_config_format_round_trips(files):
    d, run, modes = files
    r = vivjax.read_result(run)
    assert r.config_format == "yaml" and r.config == (d / "beam.yaml").read_text()
    assert r.description == DESCRIPTION
    assert yaml.safe_load(r.config) == r.config_data()
    m = vivjax.read_result(modes)
    assert m.config_format == "toml" and m.description == "toml beam"
    with h5py.File(run) as f, h5py.File(modes) as g:
        assert f.attrs["config_format"] == "yaml" and g.attrs["config_format"] == "toml"
    # a file written before the attribute existed reads as TOML
    old = d / "old.h5"
    shutil.copy(modes, old)
    with h5py.File(old, "r+") as f:
        del f.attrs["config_format"]
    assert vivjax.read_result(old).config_format == "toml"


def test_a_statics_and_modes_file(files):
    _, _, modes = files
    m = vivjax.read_result(modes)
    stored = _all_datasets(modes)
    assert m.time is None and m.dynamic is None and m.checkpoint is None
    np.testing.assert_array_equal(m.arc_length.nodes, stored["static/nodes/arc_length"][0])
    np.testing.assert_array_equal(
        m.static.effective_tension, stored[dataset_path("effective_tension", True)][0]
    )
    np.testing.assert_array_equal(m.modes.frequency, stored["modes/frequency"][0])
    assert m.units["modes/frequency"] == "Hz" and m.units["modes/shape"] == "1"
    np.testing.assert_array_equal(m.modes.shape, _Modes.shape)
    with pytest.raises(ConfigError, match="not a dynamic result file"):
        vivjax.read_result(modes, dynamic=True)


def test_part_of_a_run(files):
    _, run, _ = files
    whole = vivjax.read_result(run)
    part = vivjax.read_result(run, ["effective_tension", "position"], slice(3, 7))
    assert part.first_output == 3 and part.outputs == 10
    np.testing.assert_array_equal(part.time, whole.time[3:7])
    np.testing.assert_array_equal(part.dynamic.position, whole.dynamic.position[3:7])
    assert part.dynamic.velocity is None and set(part.dynamic.as_dict()) == {
        "effective_tension",
        "position",
    }

    def window(t):
        return slice(int(np.searchsorted(t, 0.2 - 1e-9)), None)

    late = vivjax.read_result(run, ["bending_moment"], window)
    assert late.time[0] == pytest.approx(0.2) and late.first_output == 3
    np.testing.assert_array_equal(late.dynamic.bending_moment, whole.dynamic.bending_moment[3:])


def test_refusals_name_the_file(files, tmp_path):
    _, run, _ = files
    with pytest.raises(ConfigError, match="does not exist"):
        vivjax.read_result(tmp_path / "none.h5")
    text = tmp_path / "notes.h5"
    text.write_text("not HDF5\n")
    with pytest.raises(ConfigError, match="not an HDF5 result file"):
        vivjax.read_result(text)
    broken = tmp_path / "broken.h5"
    shutil.copy(run, broken)
    with h5py.File(broken, "r+") as f:
        del f["segments/wall_tension"]
        f.attrs["outputs"] = 3
    with pytest.raises(ConfigError, match=r"no dataset /segments/wall_tension; because"):
        vivjax.read_result(broken, ["wall_tension"], check=False, why="because")
    with pytest.raises(IncompleteResultError, match="incomplete run"):
        vivjax.read_result(broken, ())
    with pytest.raises(ValueError, match="'tension' is not one of"):
        vivjax.read_result(run, ["tension"])


def test_a_writer_refuses_an_unknown_format(tmp_path):
    with pytest.raises(ValueError, match="config_format = 'json'"):
        ResultWriter(tmp_path / "x.h5", "", {}, None, config_format="json")


def test_yaml_description_in_the_plots_and_the_rebuilt_model(files, tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    from vivjax.post._load_cases import read_case
    from vivjax.post._plots import plot_result

    d, run, _ = files
    assert vivjax.load_config(d / "beam.yaml").format == "yaml"
    assert vivjax.load_config(d / "beam.toml").format == "toml"
    titles = []
    real = Figure.suptitle
    monkeypatch.setattr(Figure, "suptitle", lambda fig, t, **k: titles.append(t) or real(fig, t))
    written = plot_result(run, tmp_path / "plots")
    assert [p.name for p in written] == ["time_series.png", "envelopes.png"]
    assert titles[0] == DESCRIPTION and titles[1].startswith(DESCRIPTION + ": envelopes")
    case = read_case(run, 1.0, "yaml", None)
    assert case.config.format == "yaml" and case.config.data["description"] == DESCRIPTION
    assert case.model.n_nodes == 7 and case.time[0] == pytest.approx(0.1)


@pytest.mark.slow
def test_vivjax_statics_of_a_yaml_config_stores_yaml(tmp_path):
    from vivjax.cli import main

    cfg = tmp_path / "beam.yml"
    cfg.write_text(_yaml_config())
    out = tmp_path / "beam.h5"
    assert main(["statics", str(cfg), "-o", str(out)]) == 0
    r = vivjax.read_result(out)
    assert r.config_format == "yaml" and r.description == DESCRIPTION
    # the pinned beam carries its tension T = 1000 N (tests/cases.py) at both ends
    np.testing.assert_allclose(r.static.effective_tension, 1000.0, rtol=1e-6)
    np.testing.assert_allclose(r.static.reaction_top, [1000.0, 0.0, 0.0], atol=1e-6)
