"""The configuration tree: TOML round trip, overrides, bad input, and run.json holding it whole."""
import dataclasses
import json

import pytest

from mhmap.cli import main
from mhmap.config import ConfigError, MhmapConfig, from_dict, to_dict
from mhmap.config_io import apply_set, dump_toml, load_toml
from mhmap.errors import MhmapError, UserError


def _changed() -> MhmapConfig:
    """A tree with a changed knob in several sections, an optional set to none and a tuple."""
    c = MhmapConfig()
    return dataclasses.replace(
        c, filter=dataclasses.replace(c.filter, n_particles=17),
        motion=dataclasses.replace(c.motion, still_joint_tol=None, nominal_sigma=(0.05, 0.02, 0.03)),
        mapping=dataclasses.replace(c.mapping, relocalize=False,
                                    localize=dataclasses.replace(c.mapping.localize, motion_gate=0.2)))


@pytest.mark.parametrize("cfg", [MhmapConfig(), _changed()], ids=["defaults", "changed"])
def test_dump_then_load_gives_the_identical_tree(tmp_path, cfg):
    p = tmp_path / "c.toml"
    p.write_text(dump_toml(cfg))
    assert load_toml(p) == cfg
    assert from_dict(MhmapConfig, json.loads(json.dumps(to_dict(cfg)))) == cfg      # run.json's JSON too


def test_the_tree_holds_every_section():
    d = to_dict(MhmapConfig())
    assert {"robot", "sensing", "gait", "mapping", "filter", "explore"} <= set(d)
    assert {"icp", "divergence", "skeleton_map", "localize"} <= set(d["mapping"])
    assert "skeleton" in d["mapping"]["skeleton_map"]


def test_a_partial_file_keeps_the_other_defaults(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[filter]\nn_particles = 80\n\n[mapping.localize]\nmotion_gate = 0.2\n")
    cfg = load_toml(p)
    assert cfg.filter.n_particles == 80 and cfg.mapping.localize.motion_gate == 0.2
    assert cfg.explore == MhmapConfig().explore and cfg.filter.n_branch_bins == MhmapConfig().filter.n_branch_bins


@pytest.mark.parametrize("text,match", [
    ("[filter]\nn_particle = 3\n", r"filter\.n_particle: unknown configuration key"),
    ("[filter]\nn_particles = 3.5\n", r"filter\.n_particles: expected an integer"),
    ("[mapping.relocalize]\nx = 1\n", r"mapping\.relocalize: expected true or false"),
    ("[filter]\nn_particles = \n", r"not valid TOML"),
    ("[explore]\nmin_weight = \"none\"\n", r"explore\.min_weight: may not be none"),
])
def test_bad_files_are_refused_with_the_file_and_key(tmp_path, text, match):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(UserError, match=match) as e:
        load_toml(p)
    assert str(p) in str(e.value)


def test_set_overrides_parse_toml_values_and_refuse_unknown_keys():
    cfg = apply_set(MhmapConfig(), "motion.nominal_sigma=[0.1, 0.02, 0.03]")
    assert cfg.motion.nominal_sigma == (0.1, 0.02, 0.03)
    assert apply_set(cfg, "sensing.raster=opencv").sensing.raster == "opencv"
    assert apply_set(cfg, "motion.still_joint_tol=none").motion.still_joint_tol is None
    with pytest.raises(UserError, match=r"--set fliter\.n_particles=3: fliter: unknown"):
        apply_set(cfg, "fliter.n_particles=3")
    with pytest.raises(UserError, match="expected SECTION.KEY=VALUE"):
        apply_set(cfg, "filter.n_particles")


def test_config_errors_share_the_one_base():
    assert issubclass(ConfigError, MhmapError) and issubclass(UserError, MhmapError)
    with pytest.raises(ConfigError):
        from_dict(MhmapConfig, {"filter": 3})


def test_config_command_prints_a_file_that_loads_back(tmp_path, capsys):
    assert main(["config", "--set", "filter.n_particles=9"]) == 0
    p = tmp_path / "c.toml"
    p.write_text(capsys.readouterr().out)
    assert load_toml(p).filter.n_particles == 9
    assert main(["config", "--config", str(tmp_path / "missing.toml")]) == 2
    assert "no such configuration file" in capsys.readouterr().err


def test_run_json_holds_the_whole_tree_gait_included(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[filter]\nn_particles = 4\n")
    out = tmp_path / "run"
    assert main(["explore", "--world", "dead_end", "--max-steps", "2", "--config", str(p),
                 "--set", "explore.target_moves=30", "--out", str(out)]) == 0
    recorded = json.loads((out / "run.json").read_text())["config"]["mhmap"]
    cfg = from_dict(MhmapConfig, recorded)
    assert cfg.filter.n_particles == 4 and cfg.explore.target_moves == 30
    assert recorded["gait"] and cfg.gait == MhmapConfig().gait
