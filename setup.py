"""The one part of the packaging that pyproject.toml cannot say: the clone's training package ``baselines/``
installs as ``afsmc_baselines`` (the name ``baselines`` on the public index belongs to another project, OpenAI's
Baselines, and a top-level ``baselines`` in the wheel would shadow or be shadowed by it). In the clone
``python -m baselines.train`` keeps working; an installed wheel runs ``python -m afsmc_baselines.train``. The
modules of ``baselines/`` import each other relatively, so the same files work under both names."""

from setuptools import find_packages, setup

setup(
    packages=[*find_packages(include=["afsmc_gym", "afsmc_gym.*"]), "afsmc_baselines"],
    package_dir={"afsmc_baselines": "baselines"},
)
