"""The evaluation harness: run a set of policies on the paper's scenario and collect their indices.

>>> from afsmc_gym.sim import evaluate
>>> ev = evaluate(["CSW", "FSW", "VUFSW"], horizons=(20.0, 100.0))   # doctest: +SKIP
>>> ev.table.to_dict()["20"]["VUFSW"]["rod1"]["IAE"]                  # doctest: +SKIP

Every policy runs one episode of the longest horizon on its own env; the indices at each shorter horizon are read
on the way. Runs are independent, so ``jobs > 1`` spreads them over worker processes (the numbers are the
same as with ``jobs=1``: each run is the same deterministic computation wherever it happens).
"""

from __future__ import annotations

import os
import sys
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from afsmc_gym.parallel import adopt_loaders, loaders_for_workers, mp_context
from afsmc_gym.sim.indices import IndexTable, horizon_key
from afsmc_gym.sim.policies import AgentSpec, ControllerSpec, PolicySpec, build
from afsmc_gym.sim.rollout import Rollout, horizon_steps, simulate

if TYPE_CHECKING:
    pass

__all__ = ["PAPER_HORIZONS", "Evaluation", "default_jobs", "evaluate", "run_spec"]

#: The paper's horizons (Tables 2 and 3), in seconds.
PAPER_HORIZONS: tuple[float, float] = (20.0, 100.0)


@dataclass
class Evaluation:
    """The outcome of :func:`evaluate`: the index table, each policy's rollout, and how it was made."""

    table: IndexTable
    rollouts: dict[str, Rollout]
    horizons: tuple[str, ...]
    control_period: float
    substeps: int
    #: Wall-clock seconds the runs took (without writing files or plotting).
    elapsed: float = 0.0
    settings: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, dict[str, dict[str, dict[str, float]]]]:
        """The ``results.json`` content."""
        return self.table.to_dict()


def _as_spec(p: PolicySpec | str) -> PolicySpec:
    return ControllerSpec(p) if isinstance(p, str) else p


def run_spec(
    spec: PolicySpec,
    horizons: Sequence[float],
    control_period: float = 1e-3,
    substeps: int = 1,
    *,
    record: bool = True,
    seed: int | None = 0,
    env_kwargs: Mapping[str, Any] | None = None,
    progress: Callable[[int], None] | None = None,
) -> Rollout:
    """Build one policy and run it (see :func:`simulate`)."""
    longest = max(float(h) for h in horizons)
    built = build(spec, longest, control_period, substeps, **dict(env_kwargs or {}))
    try:
        rollout = simulate(
            built.policy,
            built.env,
            horizons,
            name=built.name,
            raw_observation=built.raw_observation,
            record=record,
            seed=seed,
            lam=built.lam,
            progress=progress,
        )
    finally:
        built.env.close()
    rollout.meta.update(built.meta)
    return rollout


# ---------------------------------------------------------------------- worker processes
_COUNTER: Any = None


def _init_worker(counter: Any, loaders: dict[str, Any]) -> None:
    global _COUNTER
    _COUNTER = counter
    adopt_loaders(loaders)


def _tick(n: int) -> None:
    with _COUNTER.get_lock():
        _COUNTER.value += n


def _run_guarded(spec: PolicySpec, kwargs: dict[str, Any], progress: Callable[[int], None] | None) -> Rollout | None:
    """Run one spec; an optional agent that fails is skipped (None) with a warning."""
    try:
        return run_spec(spec, progress=progress, **kwargs)
    except Exception as exc:
        if isinstance(spec, AgentSpec) and spec.optional:
            warnings.warn(f"skipping the agent in {spec.path}: {type(exc).__name__}: {exc}", stacklevel=2)
            return None
        raise


def _run_in_worker(spec: PolicySpec, kwargs: dict[str, Any]) -> Rollout | None:
    return _run_guarded(spec, kwargs, _tick if _COUNTER is not None else None)


def _unique(names: list[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for n in names:
        c = seen.get(n, 0) + 1
        seen[n] = c
        out.append(n if c == 1 else f"{n}-{c}")
    return out


def evaluate(
    policies: Sequence[PolicySpec | str],
    horizons: Sequence[float] = PAPER_HORIZONS,
    *,
    control_period: float = 1e-3,
    substeps: int = 1,
    record: bool = True,
    jobs: int = 1,
    progress: bool = False,
    seed: int | None = 0,
    env_kwargs: Mapping[str, Any] | None = None,
) -> Evaluation:
    """Run every policy once for ``max(horizons)`` seconds and tabulate IAE, ITAE and ISV at each horizon.

    ``policies`` are controller names ("CSW", "FSW", "VUFSW", "VUFSW-fit") or specs (:class:`ControllerSpec`,
    :class:`AgentSpec`, :class:`PolicyObject`). Controllers get ``dt = control_period``. ``jobs`` worker
    processes run the policies in parallel (1: in this process). ``progress`` shows a tqdm bar over all steps.
    ``record=False`` keeps only the indices (no traces: no figures). ``seed`` is passed to ``env.reset``.
    """
    specs = [_as_spec(p) for p in policies]
    if not specs:
        raise ValueError("evaluate needs at least one policy")
    hs = sorted({float(h) for h in horizons})
    if not hs:
        raise ValueError("evaluate needs at least one horizon")
    keys = tuple(horizon_steps(hs, control_period).values())  # validates the horizons
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    kwargs: dict[str, Any] = {
        "horizons": hs,
        "control_period": control_period,
        "substeps": substeps,
        "record": record,
        "seed": seed,
        "env_kwargs": dict(env_kwargs or {}),
    }
    total = len(specs) * round(hs[-1] / control_period)
    bar = None
    t0 = time.perf_counter()
    jobs = min(jobs, len(specs))
    results: list[Rollout | None]
    if jobs == 1:
        if progress:
            bar = _make_bar(total)
        tick = bar.update if bar is not None else None
        results = [_run_guarded(spec, kwargs, tick) for spec in specs]
    else:
        ctx = mp_context()
        counter = ctx.Value("q", 0)
        agents = any(isinstance(s, AgentSpec) for s in specs)
        init = (counter, loaders_for_workers(ctx.get_start_method()) if agents else {})
        with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_init_worker, initargs=init) as ex:
            futures: list[Future[Rollout | None]] = [ex.submit(_run_in_worker, s, kwargs) for s in specs]
            if progress:
                bar = _make_bar(total)
            pending = set(futures)
            shown = 0
            while pending:
                _, pending = wait(pending, timeout=0.1, return_when=FIRST_COMPLETED)
                if bar is not None:
                    now = counter.value
                    bar.update(now - shown)
                    shown = now
            results = [f.result() for f in futures]
    if bar is not None:
        bar.close()
    elapsed = time.perf_counter() - t0
    rollouts = [r for r in results if r is not None]
    if not rollouts:
        raise ValueError("no policy could be evaluated")

    names = _unique([r.name for r in rollouts])
    table = IndexTable()
    out: dict[str, Rollout] = {}
    for name, r in zip(names, rollouts, strict=True):
        r.name = name
        out[name] = r
        for key in keys:
            table.set(key, name, r.indices[key])
        if r.diverged_at is not None:
            table.diverged[name] = r.diverged_at
    return Evaluation(
        table=table,
        rollouts=out,
        horizons=tuple(horizon_key(h) for h in hs),
        control_period=control_period,
        substeps=substeps,
        elapsed=elapsed,
        settings={"jobs": jobs, "seed": seed, **{k: v for k, v in kwargs.items() if k != "horizons"}},
    )


def _make_bar(total: int) -> Any:
    from tqdm import tqdm

    class Bar(tqdm):  # type: ignore[type-arg]
        monitor_interval = 0  # no monitor thread: worker processes are forked while bars exist

    return Bar(total=total, unit="step", unit_scale=True, desc="evaluating", file=sys.stderr, leave=False)


def default_jobs(n_policies: int) -> int:
    """Worker processes for ``n_policies`` runs: one per policy, at most one per CPU."""
    return max(1, min(n_policies, os.cpu_count() or 1))
