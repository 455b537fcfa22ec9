"""Writing an evaluation to disk: ``results.json``, ``results.csv``, ``results.md`` and Figures 1-4 (PNG).

Every file is written atomically (:func:`afsmc_gym.vocabulary.atomic_write`): into a temporary file in the same
folder, then moved over the target with :func:`os.replace`, so a failure (or a reader) never sees a half-written
file and the previous version stays intact until the new one is complete.
"""

from __future__ import annotations

from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from afsmc_gym.io import strict, write_json
from afsmc_gym.paper.plotting import FIGURES, plot_quantity
from afsmc_gym.vocabulary import atomic_write

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from afsmc_gym.sim.harness import Evaluation

__all__ = ["strict", "write_figures", "write_json", "write_results"]


def _write_text(path: Path, text: str) -> Path:
    def put(fh: IO[Any]) -> None:
        fh.write(text)

    return atomic_write(path, put)


def write_figures(evaluation: Evaluation, out: str | Path, *, t_max: float | None = None) -> list[Path]:
    """Figures 1-4 (one PNG per quantity, all policies, joint 1 and joint 2) into ``out``; ``t_max`` limits
    the time axis (default: the shortest horizon)."""
    out = Path(out)
    if t_max is None:
        t_max = min(float(h) for h in evaluation.horizons)
    paths = []
    for quantity, stem in FIGURES.items():
        fig = plot_quantity(list(evaluation.rollouts.values()), quantity, t_max=t_max)

        def save(fh: IO[Any], fig: Figure = fig) -> None:
            fig.savefig(fh, format="png")

        paths.append(atomic_write(out / f"{stem}.png", save, binary=True))
    return paths


def write_results(
    evaluation: Evaluation, out: str | Path, *, figures: bool = True, t_max: float | None = None
) -> dict[str, Path]:
    """Write ``results.json`` (the contract layout, schema version 2: :meth:`IndexTable.to_json`),
    ``results.csv``, ``results.md`` and, if ``figures``, Figures 1-4 into the folder ``out``; returns the paths
    by name."""
    out = Path(out)
    table = evaluation.table
    paths = {
        "json": write_json(out / "results.json", table.to_json()),
        "csv": _write_text(out / "results.csv", table.to_csv()),
        "md": _write_text(out / "results.md", markdown_report(evaluation)),
    }
    if figures:
        for p in write_figures(evaluation, out, t_max=t_max):
            paths[p.stem] = p
    return paths


def markdown_report(evaluation: Evaluation) -> str:
    """``results.md``: the settings, then the tables beside the paper's."""
    cp = evaluation.control_period
    head = (
        "# Performance indices (IAE, ITAE, ISV per joint)\n\n"
        f"Control period {cp:g} s, {evaluation.substeps} plant step(s) per control period (RK4), "
        "indices integrated on the plant grid. Each figure is shown beside the paper's (Tables 2 and 3) "
        "with the ratio ours/paper.\n\n"
    )
    return head + evaluation.table.to_markdown()
