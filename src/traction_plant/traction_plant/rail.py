"""The rail along a locomotive (seed Sec. 2.1, Fig. 3.2): cleaner behind the leading axle, or a set rail under
a given axle. :class:`RailConditions` gives each axle's adhesion curve from the leading axle's."""

from __future__ import annotations

import math
from dataclasses import dataclass

from traction_contract.errors import ParameterError
from traction_plant.adhesion import REFERENCE_SLIP_M_S, AdhesionCondition, AdhesionCurve

__all__ = ["RailConditions", "rail_curve"]


def rail_curve(text: str) -> AdhesionCurve:
    """A named rail (``dry``, ``I``, ``II``, ``III``, Fig. 3.2) or ``gradient:G``, a falling branch with
    ``dmu/dDv = G`` s/m at 0.75 m/s: the syntax of a segment of ``adhesion.conditions``."""
    t = str(text).strip()
    if t.lower().startswith("gradient:"):
        try:
            g = float(t.split(":", 1)[1])
        except ValueError:
            raise ParameterError(f"{text!r}: gradient:G needs a number G, s/m") from None
        return AdhesionCurve.from_falling_gradient(g, at_slip_m_s=REFERENCE_SLIP_M_S)
    return AdhesionCurve.for_condition(AdhesionCondition.parse(t))


@dataclass(frozen=True)
class RailConditions:
    """The rail along the train: cleaner behind the leading axle, or a set rail under a given axle.

    Parameters
    ----------
    gradient_improvement_s_m_per_axle
        How much less steep each following axle's falling-branch gradient is (at the reference slip
        0.75 m/s, where curves I-III are defined, Fig. 3.2), s/m. 0: every axle on the leading axle's rail.
    axle_conditions
        ``(axle, condition)`` pairs: axle ``axle`` (2 or later; the leading axle's rail is the scenario's
        profile) runs on ``condition`` (:func:`rail_curve`) for the whole run, instead of the rule above.
    """

    gradient_improvement_s_m_per_axle: float = 0.02
    axle_conditions: tuple[tuple[int, str], ...] = ()

    def __post_init__(self) -> None:
        g = self.gradient_improvement_s_m_per_axle
        if not (isinstance(g, (int, float)) and math.isfinite(g) and 0.0 <= g <= 0.1):
            raise ParameterError(f"RailConditions.gradient_improvement_s_m_per_axle must be in [0, 0.1], got {g!r}")
        seen: set[int] = set()
        for axle, text in self.axle_conditions:
            if isinstance(axle, bool) or not isinstance(axle, int) or axle < 2:
                raise ParameterError(
                    f"rail.axle_conditions: axle {axle!r} must be an axle number 2 or later (the leading axle's "
                    "rail is the scenario's adhesion profile)"
                )
            if axle in seen:
                raise ParameterError(f"rail.axle_conditions: axle {axle} is given twice")
            seen.add(axle)
            try:
                rail_curve(text)
            except ParameterError as exc:
                raise ParameterError(f"rail.axle_conditions: axle {axle}: {exc}") from exc

    @classmethod
    def parse_axle_conditions(cls, text: str) -> tuple[tuple[int, str], ...]:
        """``"3=II, 4=gradient:-0.05"`` (the vehicle node's ``rail.axle_conditions``) to ``(axle, condition)``
        pairs; ``""``: none."""
        out = []
        for item in filter(None, (part.strip() for part in str(text).split(","))):
            axle, sep, cond = item.partition("=")
            try:
                if not sep:
                    raise ValueError
                out.append((int(axle), cond.strip()))
            except ValueError:
                raise ParameterError(
                    f"rail.axle_conditions: {item!r} is not AXLE=CONDITION (for example 3=II, 4=gradient:-0.05)"
                ) from None
        return tuple(out)

    def check_axles(self, n_axles: int, vehicle: str) -> None:
        """ParameterError when a condition names an axle the vehicle does not have."""
        for axle, _ in self.axle_conditions:
            if axle > n_axles:
                raise ParameterError(f"rail.axle_conditions names axle {axle}; {vehicle} has axles 1-{n_axles}")

    def curves(self, leading: AdhesionCurve, n_axles: int) -> list[AdhesionCurve]:
        """Each axle's curve: the leading one's, then the falling-branch gradient at 0.75 m/s raised by the
        improvement per axle (:meth:`AdhesionCurve.from_falling_gradient`), up to the dry rail's curve once
        the gradient reaches the dry one's; an axle of :attr:`axle_conditions` on its own rail."""
        dry = AdhesionCurve.for_condition(AdhesionCondition.DRY)
        dry_gradient = float(dry.gradient(REFERENCE_SLIP_M_S))
        g0 = float(leading.gradient(REFERENCE_SLIP_M_S))
        out = [leading]
        for i in range(1, n_axles):
            g = g0 + i * self.gradient_improvement_s_m_per_axle
            if self.gradient_improvement_s_m_per_axle == 0.0:
                out.append(leading)
            elif g >= dry_gradient or g0 >= dry_gradient:
                out.append(dry)
            else:
                out.append(AdhesionCurve.from_falling_gradient(g, at_slip_m_s=REFERENCE_SLIP_M_S))
        self.check_axles(n_axles, f"a vehicle of {n_axles} axles")
        for axle, text in self.axle_conditions:
            out[axle - 1] = rail_curve(text)
        return out
