"""experiments.parallel_ceiling: the fit kernel on one thread, two threads and two processes."""
import pytest

from experiments.parallel_ceiling import main, measure


def test_every_way_is_timed_in_every_round():
    m = measure(10, rounds=3)
    assert set(m) == {"one", "threads", "processes"}
    assert all(len(v) == 3 and (v > 0).all() for v in m.values())


def test_bad_sizes_are_refused(capsys):
    with pytest.raises(SystemExit):
        main(["--rounds", "0"])
    assert "--rounds must be >= 1" in capsys.readouterr().err
