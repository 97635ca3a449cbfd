"""synth → replay reproduces the recorded map byte for byte; bad input is one clean line and
loses nothing already written."""

import pytest

from mhmap.cli import main
from sim.synthetic import DEFAULT_MOTION_NOISE, SyntheticSource
from mhmap.pipeline import MappingPipeline


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    d = tmp_path_factory.mktemp("rec")
    exp = SyntheticSource("L_left_junction", seed=2, motion_noise=DEFAULT_MOTION_NOISE).run(max_nodes=12)
    exp.save(d / "experience.npz")
    MappingPipeline(mapper_kind="junction", seed=2, command="synth").run(exp, d, progress=False)
    return d


def test_replay_of_a_run_dir_reproduces_the_map(recorded, tmp_path):
    assert main(["replay", str(recorded), "--out", str(tmp_path / "a")]) == 0
    assert (tmp_path / "a" / "map.json").read_bytes() == (recorded / "map.json").read_bytes()


def test_replay_of_an_experience_file_reproduces_the_map(recorded, tmp_path):
    assert main(["replay", str(recorded / "experience.npz"), "--out", str(tmp_path / "b"), "--mapper", "junction"]) == 0
    assert (tmp_path / "b" / "map.json").read_bytes() == (recorded / "map.json").read_bytes()


def test_missing_experience_is_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["replay", str(tmp_path / "nope.npz"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "nope.npz" in err
    assert not out.exists()


def test_corrupt_experience_keeps_what_is_already_written(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip at all")
    out = tmp_path / "out"
    out.mkdir()
    (out / "map.json").write_text('{"keep": true}')
    assert main(["replay", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "bad.npz" in err
    assert (out / "map.json").read_text() == '{"keep": true}'
    assert sorted(p.name for p in out.iterdir()) == ["map.json"]
