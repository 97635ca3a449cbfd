"""The seeded pipe-network generator (issue 15): valid, reproducible, each class as promised."""
import json

import numpy as np
import pytest

from mhmap.cli import main as cli_main
from sim.truth import truth_of
from sim.worlds import WorldError, load_world, world_from_dict
from sim.generator import ARM, CLASSES, MAX_PIPE, WIDTH, _Net, _overlap, generate_world, generated_worlds

SEEDS = range(1000, 1024)          # four of each class


@pytest.fixture(scope="module")
def worlds():
    return {s: generate_world(s) for s in SEEDS}


def test_generated_worlds_valid_and_named(worlds, tmp_path):
    for s, w in worlds.items():
        cls = CLASSES[s % len(CLASSES)]
        assert w.name == f"gen_{cls}_{s}" and w.extra["class"] == cls and w.extra["seed"] == s
        again = world_from_dict(json.loads(json.dumps(w.to_dict())), "roundtrip")   # what check-world does
        assert again.free_space.equals_exact(w.free_space, 1e-9)
        assert w.extra["pipe_length"] <= MAX_PIPE
        assert len(w.free_space.interiors) == 0                                      # no loops
    p = worlds[1000].save(tmp_path / "g.json")
    assert cli_main(["check-world", str(p)]) == 0


def test_reproducible_from_seed(worlds):
    for s in (1000, 1003, 1005):
        assert json.dumps(generate_world(s).to_dict()) == json.dumps(worlds[s].to_dict())
    assert json.dumps(generate_world(1001).to_dict()) != json.dumps(worlds[1007].to_dict())
    assert [w.name for w in generated_worlds(3, 1000)] == ["gen_junction3_1000", "gen_widths_1001", "gen_curved_1002"]


def test_truth_matches_drawn_topology(worlds):
    for w in worlds.values():
        tr = truth_of(w)
        want = {"curved": 0, "bend": 0, "junction1": 1, "junction2": 2, "junction3": 3}.get(w.extra["class"])
        assert tr.n_junctions == w.extra["junctions"]
        if want is not None:
            assert tr.n_junctions == want, w.name
        else:
            assert tr.n_junctions in (0, 1)
        assert len(tr.dead_ends) == w.extra["dead_ends"]
        assert 7.0 + ARM[0] - 1.0 <= tr.length <= MAX_PIPE + 0.5     # start arm ≥ 7 m + one arm


def test_start_like_the_builtin_worlds(worlds):
    for w in worlds.values():
        x, y, th = w.start
        assert (x, y, th) == (-1.8, 0.0, 0.0)
        # the first 7 m of centreline from the start dead end are straight along +x
        tr = truth_of(w)
        first = next(c for c in tr.centreline if min(np.linalg.norm(c[[0, -1]] - [-4.8, 0.0], axis=1)) < 0.4)
        if np.linalg.norm(first[0] - [-4.8, 0.0]) > 0.4:
            first = first[::-1]
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(first, axis=0), axis=1))])
        assert np.abs(first[arc < 6.2, 1]).max() < 0.03, w.name     # body + 0.2 m ahead of the head


def test_widths_and_curvature_in_range(worlds):
    for w in worlds.values():
        ws = w.extra["widths"]
        assert all(WIDTH[0] <= v <= WIDTH[1] for v in ws)
        if w.extra["class"] == "widths":
            assert max(ws) - min(ws) >= 0.1
        else:
            assert len(ws) == 1
        assert w.pipe_width == max(ws)
    for s in (1002, 1008, 1014, 1020):       # curved: radius of curvature of the true centreline ≥ 1 m
        tr = truth_of(worlds[s])
        c = max(tr.centreline, key=len)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))])
        t = np.arange(0.0, arc[-1], 0.5)      # 0.5 m chords on the 1 cm skeleton
        p = np.column_stack([np.interp(t, arc, c[:, 0]), np.interp(t, arc, c[:, 1])])
        a, b = p[1:-1] - p[:-2], p[2:] - p[1:-1]
        turn = np.abs(np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], (a * b).sum(1)))
        chord = np.linalg.norm(a, axis=1)
        assert np.max(turn / chord) < 1.0, worlds[s].name
        assert 13.0 <= worlds[s].extra["pipe_length"] <= 25.0


def test_arm_lengths_and_no_touching():
    for s in range(2000, 2012):
        w = generate_world(s, "junction2")
        tr = truth_of(w)
        assert tr.n_junctions == 2
        # no two dead ends, and no dead end and junction, nearer than the shortest arm allows
        pts = np.vstack([tr.junctions, tr.dead_ends])
        d = np.linalg.norm(pts[:, None] - pts[None], axis=2) + np.eye(len(pts)) * 99
        assert d.min() > ARM[0] - 1.0, w.name


def test_overlap_check_rejects_crossing_arms():
    net = _Net()
    a, b, c, e = (net.node(p, k) for p, k in (((0, 0), "dead_end"), ((5, 0), "junction"),
                                               ((10, 0), "dead_end"), ((2, 3), "dead_end")))
    net.arm([(0, 0), (5, 0)], 0.4, a, b)
    net.arm([(5, 0), (10, 0)], 0.4, b, c)
    assert _overlap(net) is None
    net.arm([(5, 0), (1, 3), (2, -1)], 0.4, b, e)           # folds back across the first arm
    assert "come within" in _overlap(net)


def test_bad_inputs_refused():
    with pytest.raises(WorldError, match="unknown class 'loop'"):
        generate_world(1, "loop")
    with pytest.raises(WorldError, match="non-negative integer"):
        generate_world(-3)
    with pytest.raises(WorldError, match="non-negative integer"):
        generate_world(1.5)


def test_make_worlds_writes_loadable_files(tmp_path):
    from experiments.make_worlds import main
    assert main(["--n", "2", "--seed0", "7", "--out", str(tmp_path), "--png"]) == 0
    files = sorted(tmp_path.glob("*.json"))
    assert [f.stem for f in files] == ["gen_bend_7", "gen_junction1_8"]     # 7 % 6 = 1, 8 % 6 = 2
    for f in files:
        w = load_world(f)
        assert w.extra["seed"] in (7, 8) and (tmp_path / f"{w.name}.png").stat().st_size > 1000
