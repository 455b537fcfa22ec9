"""Tests of afsmc_gym.vocabulary: the shared names are defined once, and the old places re-export them."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from afsmc_gym import vocabulary
from afsmc_gym.vocabulary import CONTROLLER_NAMES, INDICES, JOINTS, PAPER_CONTROLLERS, PRESET_NAMES, canonical_name

ROOT = Path(__file__).resolve().parents[2]


def test_imports_nothing_from_the_package() -> None:
    tree = ast.parse(Path(vocabulary.__file__).read_text(encoding="utf-8"))
    imported = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    imported += [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    assert not [m for m in imported if m.split(".")[0] in ("afsmc_gym", "baselines")]


def test_the_config_owns_a_config_for_every_name() -> None:
    from afsmc_gym.config import CONFIG_CLASSES, POLICY_NAMES, PRESETS

    assert tuple(CONFIG_CLASSES) == PAPER_CONTROLLERS
    assert tuple(PRESETS) == PRESET_NAMES
    assert POLICY_NAMES is CONTROLLER_NAMES == ("CSW", "FSW", "VUFSW", "VUFSW-fit")


def test_public_re_exports_are_the_same_objects() -> None:
    import afsmc_gym.config as config
    import afsmc_gym.evaluation as evaluation

    assert evaluation.JOINTS is JOINTS and evaluation.INDICES is INDICES
    assert evaluation.CONTROLLER_NAMES is CONTROLLER_NAMES
    assert evaluation.atomic_write is vocabulary.atomic_write
    assert config.canonical_name is canonical_name


def test_baselines_do_not_redefine_the_names() -> None:
    pytest.importorskip("stable_baselines3")
    for module in ("report", "scoring", "train"):
        tree = ast.parse((ROOT / "baselines" / f"{module}.py").read_text(encoding="utf-8"))
        assigned = {t.id for n in ast.walk(tree) if isinstance(n, ast.Assign) for t in n.targets if hasattr(t, "id")}
        assert not assigned & {"JOINTS", "INDICES", "INDEX_NAMES", "CONTROLLERS", "CONTROLLER_NAMES", "PredictFn"}


@pytest.mark.parametrize(
    ("name", "canonical"), [("csw", "CSW"), ("Fsw", "FSW"), ("VUFSW", "VUFSW"), ("vufsw-FIT", "VUFSW-fit")]
)
def test_canonical_name(name: str, canonical: str) -> None:
    assert canonical_name(name) == canonical


@pytest.mark.parametrize(("name", "match"), [("PID", r"unknown policy 'PID'; valid names are \['CSW'"), (3, "string")])
def test_canonical_name_rejects_names_it_does_not_know(name: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        canonical_name(name, "policy")
