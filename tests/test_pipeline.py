"""Mapping pipeline: artifacts, checkpoint/resume after a simulated kill, bad input."""
import json

import numpy as np
import pytest

from mhmap.io.run_dir import read_trajectory
from mhmap.mappers import MapperError, make_mapper
from mhmap.pipeline import CHECKPOINT, MappingPipeline
from sim.synthetic import DEFAULT_MOTION_NOISE, SyntheticSource


@pytest.fixture(scope="module")
def experience():
    return SyntheticSource("T_side_junction", seed=1, motion_noise=DEFAULT_MOTION_NOISE).run(max_nodes=14)


def test_pipeline_writes_the_run_artifacts(experience, tmp_path):
    m = MappingPipeline(mapper_kind="junction", seed=1).run(experience, tmp_path, progress=False)
    assert m["frame"] == "world" and m["skeletons"]
    on_disk = json.loads((tmp_path / "map.json").read_text())
    assert on_disk["skeletons"][0]["members"] == m["skeletons"][0]["members"]
    rows = read_trajectory(tmp_path / "trajectory.csv")
    assert len(rows) == len(experience)
    est = np.array([[float(r["est_x"]), float(r["est_y"])] for r in rows])
    true = np.array([r.truth_gpac_pose[:2] for r in experience.nodes])
    assert np.allclose([float(rows[0]["true_x"]), float(rows[0]["true_y"])], true[0], atol=1e-5)
    assert np.sqrt(np.mean(np.sum((est - true) ** 2, axis=1))) < 0.3
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["status"] == "done" and run["config"]["mapper"] == "junction"
    assert (tmp_path / "map.png").stat().st_size > 0
    assert not (tmp_path / CHECKPOINT).exists()


@pytest.mark.slow
def test_resume_after_a_kill_gives_the_identical_result(experience, tmp_path):
    full = tmp_path / "full"
    MappingPipeline(mapper_kind="junction", seed=1, checkpoint_every=4).run(experience, full, progress=False)
    part = tmp_path / "part"
    with pytest.raises(KeyboardInterrupt):
        MappingPipeline(mapper_kind="junction", seed=1, checkpoint_every=4, stop_after=9).run(experience, part,
                                                                                               progress=False)
    assert (part / CHECKPOINT).exists()
    assert json.loads((part / "run.json").read_text())["status"] == "interrupted"
    MappingPipeline(mapper_kind="junction", seed=1, checkpoint_every=4).run(experience, part, progress=False)
    assert json.loads((part / "run.json").read_text())["resumed_at"] == 8
    assert (part / "map.json").read_bytes() == (full / "map.json").read_bytes()
    assert (part / "trajectory.csv").read_bytes() == (full / "trajectory.csv").read_bytes()


def test_a_checkpoint_of_another_job_is_not_used(experience, tmp_path):
    with pytest.raises(KeyboardInterrupt):
        MappingPipeline(mapper_kind="junction", seed=1, checkpoint_every=4, stop_after=5).run(experience, tmp_path,
                                                                                              progress=False)
    MappingPipeline(mapper_kind="naive", seed=1, checkpoint_every=4).run(experience, tmp_path, progress=False)
    run = json.loads((tmp_path / "run.json").read_text())
    assert "resumed_at" not in run and run["config"]["mapper"] == "naive"


@pytest.mark.parametrize("kind", ["naive", "axis"])
def test_baselines_map_without_junctions(experience, tmp_path, kind):
    m = MappingPipeline(mapper_kind=kind, seed=1).run(experience, tmp_path, progress=False)
    assert m["junctions"] == [] and len(m["skeletons"]) == 1 and m["skeletons"][0]["polylines"]


def test_unknown_mapper_is_refused():
    with pytest.raises(MapperError, match="unknown mapper"):
        make_mapper("magic")


def test_the_cli_offers_every_registered_mapper():
    from mhmap.cli import MAPPER_NAMES
    from mhmap.mappers import MAPPER_KINDS
    assert sorted(MAPPER_NAMES) == sorted(MAPPER_KINDS) and MAPPER_NAMES[0] == "pf"
