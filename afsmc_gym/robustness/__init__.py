"""Robustness benchmark: every policy over seeded, perturbed scenarios, batched on the native vector env.

>>> from afsmc_gym.robustness import RobustnessConfig, generate_scenarios, run_benchmark, summarize
>>> cfg = RobustnessConfig.from_dict({"horizon": 2.0, "monte_carlo": {"n": 50}})   # doctest: +SKIP
>>> result = run_benchmark(cfg, generate_scenarios(cfg), jobs=2)                    # doctest: +SKIP
>>> summarize(result)["VUFSW"]["indices"]["IAE"]["rod1"]["median"]                  # doctest: +SKIP

- :mod:`~afsmc_gym.robustness.config`: :class:`RobustnessConfig` (YAML, ``configs/robustness.yaml``).
- :mod:`~afsmc_gym.robustness.scenarios`: :class:`Scenario` and :func:`generate_scenarios` (nominal, one factor
  at a time, Monte Carlo), all from the config's seed.
- :mod:`~afsmc_gym.robustness.noise`: :class:`NoiseSignal` (a seeded, held noise disturbance) and
  :class:`MeasurementNoise` (seeded noise on the observation the policy sees).
- :mod:`~afsmc_gym.robustness.runner`: :func:`run_benchmark`, :func:`run_controllers` (side by side on one
  vector env, :func:`run_batches`), :func:`run_controller`, :func:`run_batch`, :func:`run_agent`.
- :mod:`~afsmc_gym.robustness.summary`: :func:`summarize`, Markdown tables, plots, :func:`write_results`.
- :mod:`~afsmc_gym.robustness.cli`: ``afsmc-gym robustness`` / ``python -m afsmc_gym.robustness``.
"""

from afsmc_gym.robustness.config import (
    DISTURBANCE_SHAPES,
    PLANT_FIELDS,
    SWEEP_FACTORS,
    MonteCarloConfig,
    RobustnessConfig,
    load_config,
)
from afsmc_gym.robustness.noise import MeasurementNoise, NoiseSignal, noisy_observation
from afsmc_gym.robustness.runner import (
    BenchmarkResult,
    PolicyRuns,
    run_agent,
    run_batch,
    run_batches,
    run_benchmark,
    run_controller,
    run_controllers,
)
from afsmc_gym.robustness.scenarios import (
    MixedDisturbance,
    Scenario,
    batch_signals,
    generate_scenarios,
    nominal_scenario,
)
from afsmc_gym.robustness.summary import summarize, summary_markdown, write_results

__all__ = [
    "DISTURBANCE_SHAPES",
    "PLANT_FIELDS",
    "SWEEP_FACTORS",
    "BenchmarkResult",
    "MeasurementNoise",
    "MixedDisturbance",
    "MonteCarloConfig",
    "NoiseSignal",
    "PolicyRuns",
    "RobustnessConfig",
    "Scenario",
    "batch_signals",
    "generate_scenarios",
    "load_config",
    "noisy_observation",
    "nominal_scenario",
    "run_agent",
    "run_batch",
    "run_batches",
    "run_benchmark",
    "run_controller",
    "run_controllers",
    "summarize",
    "summary_markdown",
    "write_results",
]
