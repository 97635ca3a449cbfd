"""World loading, validation (every bad-world case) and ground truth."""
import json

import numpy as np
import pytest

from mhmap.cli import main as cli_main
from sim.truth import truth_of
from sim.worlds import BUILTIN_WORLDS, WorldError, builder, load_world


T_WALLS = [[[-5.0, -0.2], [8.0, -0.2]],
           [[8.0, -0.2], [8.0, 0.2], [2.4, 0.2], [2.4, 5.2], [2.0, 5.2], [2.0, 0.2], [-5.0, 0.2]],
           [[-5.0, 0.2], [-5.0, -0.2]]]


def good():
    return {"name": "t", "pipe_width": 0.4, "start": {"x": -1.8, "y": 0.0, "theta": 0.0}, "walls": json.loads(json.dumps(T_WALLS))}


@pytest.mark.parametrize("name", BUILTIN_WORLDS)
def test_builtin_worlds_load(name):
    w = load_world(name)
    assert w.name == name
    assert w.free_space.area > 1.0
    assert w.free_space.contains(__import__("shapely").geometry.Point(*w.start[:2]))


def test_shared_worlds_present_and_load(shared_worlds):
    assert len(shared_worlds) == 6, f"expected the six study worlds, got {[f.name for f in shared_worlds]}"
    for f in shared_worlds:
        w = load_world(f)
        assert w.name == f.stem


def test_study_worlds_copy_equals_the_shared_files():
    """tests/data/study_worlds is the six shared study worlds byte for byte (checked against
    ../shared/worlds where the checkout has it beside; the copy's own names otherwise)."""
    from conftest import SHARED_WORLDS, STUDY_WORLDS_COPY
    copy = {f.name: f.read_bytes() for f in STUDY_WORLDS_COPY.glob("*.json")}
    assert sorted(copy) == sorted(f"{n}.json" for n in ("T_side_junction", "T_bottom_junction", "Y_junction",
                                                           "cross_junction", "L_left_junction", "60_left_junction"))
    shared = {f.name: f.read_bytes() for f in SHARED_WORLDS.glob("*.json")} if SHARED_WORLDS.is_dir() else copy
    assert shared == copy


def test_builtins_match_shared_geometry(shared_worlds):
    for f in shared_worlds:
        a, b = load_world(f), load_world(f.stem)
        assert a.free_space.symmetric_difference(b.free_space).area < 1e-9
        np.testing.assert_allclose(a.start, b.start)


@pytest.mark.parametrize("name,junctions", [("straight", 0), ("T_side_junction", 1), ("T_bottom_junction", 1),
                                            ("Y_junction", 1), ("cross_junction", 1), ("L_left_junction", 0),
                                            ("60_left_junction", 0)])
def test_truth_junction_counts(name, junctions):
    tr = truth_of(name)
    assert tr.n_junctions == junctions
    if junctions:
        # the study's junctions sit at x ≈ 2.2 on the main pipe
        assert np.linalg.norm(tr.junctions[0] - [2.2, 0.0]) < 0.15


def test_truth_centreline_is_central():
    tr = truth_of("straight")
    pts = tr.centreline_points()
    assert np.abs(pts[:, 1]).max() < 0.02
    assert tr.length > 15.0
    assert tr.distance_to_centreline([[0.0, 0.1]])[0] == pytest.approx(0.1, abs=0.02)


@pytest.mark.parametrize("make,junctions", [
    (lambda: builder.straight_pipe(width=0.3), 0), (lambda: builder.straight_pipe(width=0.6), 0),
    (lambda: builder.bend(60.0), 0), (lambda: builder.bend(90.0), 0),
    (lambda: builder.junction("T_side"), 1), (lambda: builder.junction("T_bottom"), 1),
    (lambda: builder.junction("Y", 60.0), 1), (lambda: builder.junction("X"), 1),
    (lambda: builder.curved_pipe(1), 0), (lambda: builder.curved_pipe(2), 0)])
def test_builder_worlds_validate(make, junctions, tmp_path):
    w = make()
    assert truth_of(w).n_junctions == junctions
    # the output is a valid world file
    p = w.save(tmp_path / "w.json")
    assert load_world(p).free_space.symmetric_difference(w.free_space).area < 1e-6


def _write(tmp_path, text):
    p = tmp_path / "bad.json"
    p.write_text(text)
    return p


BAD = [
    ("not json", lambda d: "{not json", "not JSON"),
    ("not object", lambda d: "[1, 2]", "must be a JSON object"),
    ("missing walls", lambda d: json.dumps({k: v for k, v in d.items() if k != "walls"}), "missing key walls"),
    ("missing start.theta", lambda d: json.dumps({**d, "start": {"x": 0, "y": 0}}), "start.theta"),
    ("string coordinate", lambda d: json.dumps(d).replace("[2.4, 5.2]", "[2.4, \"5.2\"]"), "walls[1][3][1] must be a number"),
    ("NaN coordinate", lambda d: json.dumps(d).replace("[2.4, 5.2]", "[NaN, 5.2]"), "walls[1][3][0] is not finite"),
    ("Infinity width", lambda d: json.dumps({**d, "pipe_width": float("inf")}), "'pipe_width' is not finite"),
    ("one-point wall", lambda d: json.dumps({**d, "walls": d["walls"] + [[[0.0, 0.0]]]}), "walls[3] has 1 point"),
    ("encloses nothing", lambda d: json.dumps({**d, "walls": [[[0, 0], [1, 0]], [[0, 1], [1, 1]]]}), "enclose no region"),
    ("start outside", lambda d: json.dumps({**d, "start": {"x": 20.0, "y": 0.0, "theta": 0.0}}), "outside the free space"),
    ("robot does not fit", lambda d: json.dumps({**d, "start": {"x": 0.0, "y": 0.0, "theta": 1.5708}}), "does not fit"),
    ("too narrow", lambda d: json.dumps({**d, "pipe_width": 0.04}), "not wider than the robot"),
]


@pytest.mark.parametrize("label,make,message", BAD, ids=[b[0] for b in BAD])
def test_bad_worlds_refused_clearly(tmp_path, capsys, label, make, message):
    p = _write(tmp_path, make(good()))
    with pytest.raises(WorldError) as ei:
        load_world(p)
    assert message in str(ei.value)
    assert str(p) in str(ei.value)
    # the command: non-zero exit, one line, no traceback
    rc = cli_main(["check-world", str(p)])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and "Traceback" not in err and message in err


def test_pinch_narrower_than_robot_is_located(tmp_path):
    # a straight pipe with a 3 cm pinch at x = 5
    walls = [[[-5, -0.2], [4.9, -0.2], [5.0, -0.015], [5.1, -0.2], [11, -0.2], [11, 0.2], [5.1, 0.2], [5.0, 0.015], [4.9, 0.2], [-5, 0.2]]]
    p = _write(tmp_path, json.dumps({**good(), "walls": walls}))
    with pytest.raises(WorldError, match=r"narrower than the robot .* near \(5\.0"):
        load_world(p)


def test_check_world_accepts_shared_and_builtin(capsys, shared_worlds):
    for f in shared_worlds:
        assert cli_main(["check-world", str(f)]) == 0
    assert cli_main(["check-world", "straight"]) == 0
    out = capsys.readouterr().out
    assert "valid world 'straight'" in out and "valid world 'cross_junction'" in out


def test_worlds_command_json(capsys):
    assert cli_main(["worlds", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == list(BUILTIN_WORLDS)
    by = {r["name"]: r for r in rows}
    assert by["T_side_junction"]["junctions"] == 1 and by["straight"]["junctions"] == 0
    assert by["straight"]["pipe_length"] > 15


def test_unknown_world_name():
    with pytest.raises(WorldError, match="neither a built-in world"):
        load_world("no_such_world")


def test_lone_polyline_is_closed(tmp_path):
    ring = [[-5, -0.2], [11, -0.2], [11, 0.2], [-5, 0.2]]   # not closed explicitly
    w = load_world(_write(tmp_path, json.dumps({**good(), "walls": [ring]})))
    assert w.free_space.area == pytest.approx(16 * 0.4)
