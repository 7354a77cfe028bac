"""Design-time tools of the controller: what makes the stored tunings, never imported by a node.

:func:`random_search_nelder_mead` is the one optimiser the three tuners use (the modal state poles,
:mod:`traction_controller.tuning`; the virtual absorber on the observer,
:mod:`traction_controller.observer_absorber`; the virtual filters, :mod:`traction_controller.virtual_filters`).
:class:`SlipLoop` is the one closed-loop harness of the offline measurements (the nonlinear damping limits,
the campaign's events, the plant tests' PI loop).
"""

from __future__ import annotations

from traction_controller.design._closed_loop import Controller, SlipLoop, ramp
from traction_controller.design._search import SearchResult, random_search_nelder_mead

__all__ = ["Controller", "SearchResult", "SlipLoop", "ramp", "random_search_nelder_mead"]
