"""Tests of afsmc_gym.config: the paper's defaults, YAML loading and validation."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
import yaml

from afsmc_gym.config import (
    CONFIG_CLASSES,
    CSWConfig,
    FSWConfig,
    VUFSWConfig,
    config_from_dict,
    default_config,
    load_configs,
    paper_yaml,
)

PAPER_YAML = Path(__file__).resolve().parents[2] / "configs" / "paper.yaml"


def test_defaults_are_section_5() -> None:
    v = VUFSWConfig()
    assert v.lam == (5.0, 5.0) and v.gamma1 == 1.0 and v.gamma3 == 8.0 and v.gamma == 1.0
    assert v.Me == (2.0, 1.0) and v.M == (2.0, 2.0) and v.beta0 == (5.0, 1.0)
    assert v.vu_lambda == 0.95 and v.vu_k == 1.0
    assert v.theta_s0 == (-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0) and v.theta_e0 == 0.0
    f = FSWConfig()
    assert f.gamma2 == 8.0 and f.Ms == (50.0, 20.0) and f.fsw_contracted_input is False
    c = CSWConfig()
    assert c.eta == (13.0, 6.0) and c.k0 == 0.0 and c.csw_omega_hat is False


def test_repo_yaml_equals_embedded_defaults() -> None:
    loaded = load_configs(PAPER_YAML)
    assert set(loaded) == set(CONFIG_CLASSES)
    for name, cls in CONFIG_CLASSES.items():
        assert loaded[name] == cls()
    assert PAPER_YAML.read_text(encoding="utf-8") == paper_yaml()


@pytest.mark.parametrize("name", ["csw", "FSW", "VuFsW"])
def test_default_config_by_name(name: str) -> None:
    assert default_config(name) == CONFIG_CLASSES[name.upper()]()


def test_unknown_key_names_it_and_lists_valid_ones() -> None:
    with pytest.raises(ValueError, match=r"'gamma4'.*valid keys are \[.*'gamma3'"):
        VUFSWConfig.from_dict({"gamma4": 1.0})
    with pytest.raises(ValueError, match="'eta'"):
        config_from_dict("FSW", {"eta": [1.0, 2.0]})  # a CSW key is not an FSW key
    with pytest.raises(ValueError, match="unknown controller 'PID'"):
        default_config("PID")


@pytest.mark.parametrize(
    ("cls", "values", "match"),
    [
        (VUFSWConfig, {"M": [1.0, 2.0, 3.0]}, "M must have length 2"),
        (FSWConfig, {"theta_s0": [0.0, 1.0]}, "theta_s0 must have length 7"),
        (CSWConfig, {"eta": [-1.0, 6.0]}, "eta must be >= 0"),
        (VUFSWConfig, {"gamma3": -8.0}, "gamma3 must be >= 0"),
        (FSWConfig, {"Ms": [50.0, -1.0]}, "Ms must be >= 0"),
        (CSWConfig, {"dt": 0.001}, "dt is not a CSWConfig key: a controller integrates its laws at the control"),
        (CSWConfig, {"lam": [5.0, 0.0]}, "lam must be > 0"),
        (CSWConfig, {"gamma1": math.nan}, "gamma1 must be finite"),
        (VUFSWConfig, {"beta0": [math.inf, 1.0]}, "beta0 must be finite"),
        (CSWConfig, {"k0": "fast"}, "k0 must be a real number"),
        (CSWConfig, {"k0": True}, "k0 must be a real number"),
        (CSWConfig, {"csw_omega_hat": 1}, "csw_omega_hat must be true or false"),
        (VUFSWConfig, {"vu_lambda": 1.0}, "vu_lambda must be < 1"),
        (CSWConfig, {"eq_sets": 1}, "eq_sets must be an integer >= 2"),
        (CSWConfig, {"lam": 5.0}, "lam must be a list of 2 numbers"),
    ],
)
def test_bad_values_raise_naming_the_key(cls: type, values: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        cls.from_dict(values)


def test_yaml_strings_like_1e6_are_converted(tmp_path: Path) -> None:
    path = tmp_path / "c.yaml"
    path.write_text("VUFSW:\n  M: [1e6, 2]\n  gamma3: 1e1\nfsw: {fsw_contracted_input: true}\n", encoding="utf-8")
    assert yaml.safe_load(path.read_text())["VUFSW"]["gamma3"] == "1e1"  # PyYAML's reading
    cfgs = load_configs(path)
    assert cfgs["VUFSW"].M == (1e6, 2.0) and cfgs["VUFSW"].gamma3 == 10.0
    assert cfgs["FSW"].fsw_contracted_input is True and cfgs["FSW"].gamma2 == 8.0
    assert "CSW" not in cfgs


def test_yaml_errors_name_file_and_section(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text("CSW:\n  etta: [1, 2]\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"bad.yaml: section 'CSW'.*'etta'"):
        load_configs(path)
    path.write_text("LQR: {}\n", encoding="utf-8")
    with pytest.raises(ValueError, match="unknown controller 'LQR'"):
        load_configs(path)
    path.write_text("YAML .inf:\n", encoding="utf-8")
    with pytest.raises(ValueError):
        load_configs(path)
    path.write_text("CSW: {k0: .inf}\n", encoding="utf-8")
    with pytest.raises(ValueError, match="k0 must be finite"):
        load_configs(path)


def test_replace_and_round_trip() -> None:
    c = VUFSWConfig().replace(M=[5, 5])
    assert c.M == (5.0, 5.0) and isinstance(c, VUFSWConfig)
    assert VUFSWConfig.from_dict(c.to_dict()) == c
    with pytest.raises(ValueError, match="'Mx'"):
        c.replace(Mx=1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.M = (1.0, 1.0)  # type: ignore[misc]


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (
            "VUFSW:\n  eta: [1, 2]\n  gamma1: 2\n  eta: [3, 4]\n",
            r"line 4, column 3: not valid YAML: duplicate key 'eta' \(first on line 2\)",
        ),
        (
            "CSW:\n  eta: [1, 2]\nFSW: {}\nCSW:\n  k0: 1.0\n",
            r"line 4, column 1: not valid YAML: duplicate key 'CSW' \(first on line 1\)",
        ),
        (
            "VUFSW: {gamma1: 2, gamma1: 3}\n",
            r"line 1, column 20: not valid YAML: duplicate key 'gamma1' \(first on line 1\)",
        ),
    ],
)
def test_a_key_written_twice_is_refused_with_file_and_line(text: str, match: str, tmp_path: Path) -> None:
    """PyYAML keeps the last of two equal keys without a word; the project's reader refuses them."""
    path = tmp_path / "dup.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=rf"dup\.yaml, {match}"):
        load_configs(path)


def test_a_section_written_twice_with_another_case_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "case.yaml"
    path.write_text("VUFSW:\n  gamma1: 2.0\nvufsw:\n  gamma2: 3.0\n")
    with pytest.raises(ValueError, match=r"case\.yaml: sections 'VUFSW' and 'vufsw' both set VUFSW"):
        load_configs(path)
    path.write_text("VUFSW:\n  gamma1: 2.0\nVUFSW-fit:\n  gamma3: 3.0\n")  # two presets: two sections, fine
    assert set(load_configs(path)) == {"VUFSW", "VUFSW-fit"}


def test_the_training_configs_refuse_a_duplicated_key(tmp_path: Path) -> None:
    from baselines.config import load_train_config

    path = tmp_path / "sac.yaml"
    path.write_text("algo: sac\nn_timesteps: 1000\neval_freq: 100\nn_timesteps: 2000\n")
    with pytest.raises(ValueError, match=r"sac\.yaml, line 4, column 1: not valid YAML: duplicate key 'n_timesteps'"):
        load_train_config(path)
