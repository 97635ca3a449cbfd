"""``mhmap explore --steps K``: the mapping half and the resume path, on a recorded experience
(the Bullet half is covered by the gait/Bullet smoke tests)."""
import argparse
import json

import numpy as np
import pytest

from mhmap.cli import UserError
from mhmap.io.experience import Experience
from sim.commands.explore import run
from sim.synthetic import SyntheticSource


def _args(out, **kw):
    a = dict(world="T_side_junction", seed=3, out=str(out), seconds=0.0, gui=False, steps=2, mapper="junction",
             particles=None, n_jobs=None)
    a.update(kw)
    return argparse.Namespace(**a)


def test_explore_maps_a_saved_experience_without_rerunning_the_physics(tmp_path, capsys):
    exp = SyntheticSource("T_side_junction", seed=3).run("explore", max_nodes=8)
    exp.meta.update(plan="ff", source="bullet")          # as BulletSource would have written it
    out = tmp_path / "run"
    out.mkdir()
    exp.save(out / "experience.npz")
    assert run(_args(out)) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "done" and info["command"] == "explore"
    m = json.loads((out / "map.json").read_text())
    assert m["frame"] == "world" and m["skeletons"]
    assert (out / "map_over_walls.png").stat().st_size > 1000
    assert "8 sweep nodes" in capsys.readouterr().out
    # the experience on disk is the one given (not replaced by a new physics run)
    assert len(Experience.load(out / "experience.npz")) == 8


def test_explore_refuses_bad_steps_and_mapper_before_any_physics(tmp_path):
    with pytest.raises(UserError, match="--steps"):
        run(_args(tmp_path / "a", steps=-2))
    with pytest.raises(UserError, match="particles"):
        run(_args(tmp_path / "b", mapper="pf", particles=0))
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
