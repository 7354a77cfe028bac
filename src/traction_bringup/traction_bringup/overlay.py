"""Overlay plots of two versions of one signal by step (``traction resim --plot``, ``traction diff --plot``).

Each :class:`Overlay` becomes one PNG: the two signals over the header's ``step`` on top, their difference
(B - A) below, so that the first step where they part is where the lower trace leaves zero. A state (the
controller's looping state machine, Fig. 6.17) is drawn as a step function with the state names on its axis.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from traction_contract.errors import ParameterError


@dataclass(frozen=True)
class Overlay:
    """Two versions of one signal on the same steps: ``a`` (the recording, bag A) and ``b`` (the
    resimulation, bag B)."""

    name: str  #: the file stem (a topic's slashes and dots become ``_``)
    title: str
    unit: str
    steps: np.ndarray
    a: np.ndarray
    b: np.ndarray
    label_a: str
    label_b: str
    #: a state's names by value (a step function with named levels), or empty for a continuous signal
    levels: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.steps)
        if len(self.a) != n or len(self.b) != n:
            raise ParameterError(
                f"overlay {self.name}: {n} steps but {len(self.a)} and {len(self.b)} values; they must be as many"
            )

    @property
    def file_name(self) -> str:
        return re.sub(r"[^A-Za-z0-9_-]+", "_", self.name).strip("_") + ".png"


def write_overlays(out_dir: str | Path, overlays: Sequence[Overlay]) -> list[Path]:
    """One PNG per overlay in ``out_dir`` (created); returns the paths in the order given.

    Raises
    ------
    ParameterError
        ``out_dir`` exists and is not a directory, or cannot be created.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError(f"--plot {out}: cannot create the directory ({exc.strerror})") from None
    paths = []
    for o in overlays:
        fig, (top, low) = plt.subplots(2, 1, sharex=True, figsize=(9, 5.5), height_ratios=(3, 1))
        style = "steps-post" if o.levels else "default"
        top.plot(o.steps, o.a, label=o.label_a, lw=1.6, drawstyle=style)
        top.plot(o.steps, o.b, label=o.label_b, lw=0.9, ls="--", drawstyle=style)
        low.plot(o.steps, np.asarray(o.b, float) - np.asarray(o.a, float), lw=0.9, color="C3", drawstyle=style)
        if o.levels:
            top.set_yticks(range(len(o.levels)), o.levels)
        top.set_title(o.title)
        top.set_ylabel(o.unit)
        low.set_ylabel(f"{o.label_b} - {o.label_a}")
        low.set_xlabel("step")
        top.legend(loc="best")
        for ax in (top, low):
            ax.grid(True, alpha=0.3)
        fig.tight_layout()
        path = out / o.file_name
        fig.savefig(path, dpi=90)
        plt.close(fig)
        paths.append(path)
    return paths
