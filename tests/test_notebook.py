"""The hypotheses notebook runs headless on a small run made here (fails if any cell fails)."""
import os
from pathlib import Path

import nbformat
import numpy as np
import pytest
from nbclient import NotebookClient

from mhmap.config import FilterConfig, MhmapConfig
from mhmap.filter.mapper import ParticleFilterMapper
from mhmap.io.run_dir import RunDir
from conftest import body_sensed, synthetic_experience as experience

NB = Path(__file__).resolve().parents[1] / "notebooks" / "hypotheses.ipynb"


@pytest.mark.slow
def test_hypotheses_notebook_executes(tmp_path):
    exp = experience("straight", 3, 6)
    m = ParticleFilterMapper(MhmapConfig(filter=FilterConfig(n_particles=6)), np.random.default_rng(0))
    m.set_origin(np.asarray(exp.meta["start"], float))
    for r in exp.nodes:
        m.add_node(r, body_sensed(r))
    rd = RunDir(tmp_path, command="test", world="straight", seed=3)
    rd.write_map(m.to_map_dict())
    m.write_artifacts(tmp_path)
    rd.finish()
    nb = nbformat.read(NB, as_version=4)
    os.environ["MHMAP_RUN_DIR"] = str(tmp_path)
    NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(NB.parents[1])}}).execute()
    assert (tmp_path / "hypotheses_map.png").exists()
    out = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "6 nodes, 6 particles, world straight" in out
