"""The paired comparison of two scored run sets (experiments.compare_runs)."""
import json

import pytest

from experiments.compare_runs import RowsError, compare, load_rows, main, sign_test


def _write(path, rows):
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return path


def _row(world, seed, ok, kind="explore", cov=None):
    return {"kind": kind, "world": world, "seed": seed, "topology_ok": True,
            "coverage": cov if cov is not None else (0.95 if ok else 0.7), "centreline_error": 0.05 if ok else 0.2}


def test_sign_test_is_the_exact_two_sided_binomial():
    assert sign_test(8, 2) == pytest.approx(2 * (1 + 10 + 45) / 1024)
    assert sign_test(0, 0) == 1.0 and sign_test(3, 3) == 1.0
    assert sign_test(0, 6) == pytest.approx(2 / 64)


def test_runs_are_paired_by_key_and_flips_named(tmp_path, capsys):
    base = _write(tmp_path / "b.jsonl", [_row("straight", 0, True), _row("straight", 1, False), _row("Y", 0, True),
                                         _row("Y", 1, True), _row("Y", 9, True),
                                         {"key": "g", "world": "gen_bend_2005", "seed": 0, "condition": "nominal",
                                          "mapper": "pf", "status": "failed", "topology_ok": True, "coverage": 1.0,
                                          "centreline_error": 0.01}])
    cand = _write(tmp_path / "c.jsonl", [_row("straight", 0, True), _row("straight", 1, True), _row("Y", 0, False),
                                         _row("Y", 1, True, cov=0.91),
                                         {"key": "g", "world": "gen_bend_2005", "seed": 0, "condition": "nominal",
                                          "mapper": "pf", "status": "done", "topology_ok": True, "coverage": 1.0,
                                          "centreline_error": 0.01}])
    s = {x["group"]: x for x in compare(load_rows(base), load_rows(cand))}
    e = s["explore"]
    assert (e["runs"], e["base_pass"], e["cand_pass"], e["unpaired"]) == (4, 3, 3, 1)
    assert e["better"] == [("explore", "straight", 1)] and e["worse"] == [("explore", "Y", 0)]
    g = s["generated:nominal:pf"]
    assert (g["base_pass"], g["cand_pass"]) == (0, 1)         # a failed run does not pass, whatever its scores
    assert main([str(base), str(cand)]) == 0
    out = capsys.readouterr().out
    assert "explore better: straight s1" in out and "explore worse: Y s0" in out


def test_bad_row_files_say_where(tmp_path):
    bad = tmp_path / "bad.jsonl"
    bad.write_text(json.dumps(_row("straight", 0, True)) + "\n{not json\n")
    with pytest.raises(RowsError, match=r"bad\.jsonl:2: not a JSON row"):
        load_rows(bad)
    bad.write_text(json.dumps({"kind": "explore", "seed": 0}) + "\n")
    with pytest.raises(RowsError, match=r"bad\.jsonl:1: a row needs 'world' and 'seed'"):
        load_rows(bad)
    with pytest.raises(RowsError, match="no such row file"):
        load_rows(tmp_path / "missing.jsonl")
    with pytest.raises(SystemExit):
        main([str(tmp_path / "missing.jsonl")])       # files come in pairs
