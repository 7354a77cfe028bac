"""``traction run ...`` with parts of the nodes' work taken out, for ``benchmarks/embedded_work.py`` only.

``TRACTION_ABLATE`` names what is removed (comma-separated); every other line of the run is the product's:

* ``plant``: :meth:`traction_plant.simulation.Simulator.advance` only counts the step (the drive-train's
  state stands still; its outputs, messages and publishes are computed and sent as usual);
* ``recorder``: :meth:`traction_monitor.bag.BagWriter.write` only counts the message (nothing reaches the
  MCAP writer, so the run's own bag check reports the messages as lost: expected here).

Only the embedded graph (every node in this process) is ablated: a graph file's other processes import
the product unchanged. Usage: ``TRACTION_ABLATE=plant,recorder python benchmarks/_ablated_run.py run ...``.
"""

from __future__ import annotations

import os
import sys

from traction_bringup.cli import main
from traction_monitor.bag import BagWriter
from traction_plant.simulation import Simulator

ABLATIONS = ("plant", "recorder")


def _advance_counting(self: Simulator, torque_reference_nm: float) -> None:
    self.step_index += 1


def _write_counting(
    self: BagWriter, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None
) -> None:
    self.counts[topic] += 1


def ablate(names: list[str]) -> None:
    """Replace the named parts (:data:`ABLATIONS`); an unknown name is refused."""
    for name in names:
        if name == "plant":
            Simulator.advance = _advance_counting  # type: ignore[method-assign]
        elif name == "recorder":
            BagWriter.write = _write_counting  # type: ignore[method-assign]
        else:
            raise SystemExit(f"TRACTION_ABLATE: unknown part {name!r}; choose from {', '.join(ABLATIONS)}")


if __name__ == "__main__":
    ablate([n for n in os.environ.get("TRACTION_ABLATE", "").split(",") if n])
    sys.exit(main(sys.argv[1:]))
