"""The robustness app: every policy over seeded, perturbed scenarios (sweeps and Monte Carlo, batched on the
native vector env), and the robustness leaderboard (:mod:`afsmc_gym.robustness.leaderboard`).

```python
from afsmc_gym.robustness import RobustnessConfig, generate_scenarios, run_benchmark, summarize
cfg = RobustnessConfig.from_dict({"horizon": 2.0, "monte_carlo": {"n": 50}})
result = run_benchmark(cfg, generate_scenarios(cfg), jobs=2)
summarize(result)["VUFSW"]["indices"]["IAE"]["rod1"]["median"]
```

- :mod:`~afsmc_gym.robustness.config`: :class:`RobustnessConfig` (YAML, ``configs/robustness.yaml``).
- :mod:`~afsmc_gym.robustness.scenarios`: :class:`Scenario`, the one record of a run for both protocols (plant,
  signals, initial state, measurement noise, actuator effects, reset seed), and :func:`generate_scenarios`
  (nominal, one factor at a time, Monte Carlo), all from the config's seed.
- :mod:`~afsmc_gym.robustness.noise`: :class:`NoiseSignal` (a seeded, held noise disturbance) and
  :class:`MeasurementNoise` (seeded noise on the observation the policy sees).
- :mod:`~afsmc_gym.robustness.runner`: :func:`run_benchmark`, :func:`run_controllers` (side by side on one
  vector env, :func:`run_batches`), :func:`run_controller`, :func:`run_batch`, :func:`run_agent`.
- :mod:`~afsmc_gym.robustness.stats`: :func:`summarize`, :func:`sweep_table`, :func:`findings`.
- :mod:`~afsmc_gym.robustness.tables`: the Markdown tables, :func:`monte_carlo_markdown`, :func:`summary_markdown`.
- :mod:`~afsmc_gym.robustness.plots`: :func:`plot_sweeps`, :func:`plot_monte_carlo`.
- :mod:`~afsmc_gym.robustness.files`: :func:`run_rows`, :func:`write_results`, :func:`load_results`,
  :func:`write_docs`.
- :mod:`~afsmc_gym.cli.robustness`: ``afsmc-gym robustness`` / ``python -m afsmc_gym.robustness``.
- :mod:`~afsmc_gym.robustness.leaderboard`: the leaderboard, the app's second protocol (fixed evaluation
  points, entries re-run and scored), ``afsmc-gym leaderboard``; ``afsmc_gym.leaderboard`` is its old path.
  Both protocols run on the one runner with the one scenario record (the leaderboard's points become
  :class:`Scenario` records), and share the effects (:mod:`afsmc_gym.wrappers.effects`), the CVaR
  (:func:`~.stats.cvar`), the command-line options (:mod:`afsmc_gym.cli.args`) and the output lock and writers
  (:mod:`afsmc_gym.io`).
"""

from afsmc_gym.robustness.config import (
    DISTURBANCE_SHAPES,
    PLANT_FIELDS,
    SWEEP_FACTORS,
    MonteCarloConfig,
    RobustnessConfig,
    load_config,
)
from afsmc_gym.robustness.files import FIGURES, load_results, run_rows, write_docs, write_results
from afsmc_gym.robustness.noise import MeasurementNoise, NoiseSignal, noisy_observation
from afsmc_gym.robustness.plots import plot_monte_carlo, plot_sweeps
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
from afsmc_gym.robustness.stats import findings, summarize, sweep_table
from afsmc_gym.robustness.tables import monte_carlo_markdown, summary_markdown

__all__ = [
    "DISTURBANCE_SHAPES",
    "FIGURES",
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
    "findings",
    "generate_scenarios",
    "load_config",
    "load_results",
    "monte_carlo_markdown",
    "noisy_observation",
    "nominal_scenario",
    "plot_monte_carlo",
    "plot_sweeps",
    "run_agent",
    "run_batch",
    "run_batches",
    "run_benchmark",
    "run_controller",
    "run_controllers",
    "run_rows",
    "summarize",
    "summary_markdown",
    "sweep_table",
    "write_docs",
    "write_results",
]
