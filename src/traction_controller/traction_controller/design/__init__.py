"""Design-time tools of the controller: what makes the stored tunings, never imported by a node.

:func:`random_search_nelder_mead` is the one optimiser the three tuners use (the modal state poles,
:mod:`traction_controller.tuning`; the virtual absorber on the observer,
:mod:`traction_controller.observer_absorber`; the virtual filters, :mod:`traction_controller.virtual_filters`).
"""

from __future__ import annotations

from traction_controller.design._search import SearchResult, random_search_nelder_mead

__all__ = ["SearchResult", "random_search_nelder_mead"]
