"""The numeric path's values: the motor limit, one shift at given parameters, one scenario,
and the verdict of a check."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from ..jsonable import jsonable
from ..runtime import torque_available

DEFAULT_TRANSFER_TIME = 0.2  # s, t_tr of Theorem 2 (contract default)
#: Theorem 2's torque-transfer shapes: the best admissible one inside the window t_tr (the
#: off-going torque falling at the rate limit), and the paper's linear ramp over t_tr.
TRANSFER_PROFILES = ("rate-limited", "linear")
DEFAULT_DTDT_MAX = 20000.0  # N m/s, clutch torque-rate limit when a vehicle file has none


@dataclass(frozen=True)
class Motor:
    """Motor limit T_avail(w) = min(T_max, P_max / w) and speed limit w_max (SI)."""

    P_max: float
    T_max: float
    w_max: float

    def T_avail(self, w):
        if isinstance(w, (float, int)):  # the hot path inside the ODE right-hand sides
            # min(T_max, P_max / w), without dividing by a w so small that P_max / w overflows
            return self.P_max / w if w > 0 and self.P_max < self.T_max * w else self.T_max
        return torque_available(self.T_max, self.P_max, w)


@dataclass(frozen=True)
class Shift:
    """One shift of one architecture at given parameter values."""

    arch: str
    name: str
    off: str
    on: str
    off_kind: str
    on_kind: str
    consts: dict[str, float]

    @property
    def off_one_way(self) -> bool:
        """The off-going element is a one-way clutch or brake."""
        return self.off_kind.startswith("one-way")

    @property
    def on_one_way(self) -> bool:
        """The on-coming element is a one-way clutch or brake."""
        return self.on_kind.startswith("one-way")

    @property
    def upshift(self) -> bool:
        """The ratio falls in the direction of travel (|r_B| < |r_A|; a shift between two
        reverse gears too)."""
        return abs(self.consts["r_A"]) > abs(self.consts["r_B"])


@dataclass(frozen=True)
class Scenario:
    """A gearshift scenario: start speed, prescribed acceleration, and what follows (SI).

    ``T_o`` is the wheel load (Definition 1) and ``w_out0``, ``a_out`` the output-shaft speed
    and acceleration of the no-jerk trajectory; ``T_m0`` and ``T_A0`` are the motor and
    off-going torques in gear A at the start, ``dtd`` the driver torque demand (fraction).
    """

    v0: float
    a: float
    T_v: float
    T_o: float
    w_out0: float
    a_out: float
    T_m0: float
    T_A0: float
    dtd: float


@dataclass
class Verdict:
    """The answer of ``gearsym check`` (contract keys plus details)."""

    architecture: str
    shift: str
    feasible: bool | None
    theorem: str
    reason: str
    values: dict = field(default_factory=dict)
    conditions: dict = field(default_factory=dict)
    parameters: dict | None = None  # what the check used (Setup.parameters), set by callers
    #: builds the witness of a feasible verdict on first use (``witness``); map never does
    witness_builder: Callable[[], dict | None] | None = field(default=None, repr=False,
                                                              compare=False)
    _witness: dict | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def witness(self) -> dict | None:
        """The actuation behind a feasible verdict (docs/certify.md): the construction of the
        deciding theorem's proof (or the oracle's), from the scenario's state to a short hold
        in gear B, as phases and samples; None for a verdict that is not feasible. Built on
        first use (``gearsym.numeric.certify.witness``)."""
        if "witness" in self.values:  # the oracle's
            return self.values["witness"]
        if not self.feasible:
            return None
        if self._witness is None and self.witness_builder is not None:
            self._witness = self.witness_builder()
        return self._witness

    def as_json(self) -> dict:
        out = {"architecture": self.architecture, "shift": self.shift,
               "feasible": self.feasible, "theorem": self.theorem, "reason": self.reason,
               **self.values, "conditions": self.conditions}
        if "witness" not in out and self._witness is not None and self.feasible:
            out["witness"] = self._witness  # once built (check's JSON builds it)
        if self.parameters is not None:
            out["parameters"] = self.parameters
        return out

    def to_dict(self) -> dict:
        """The JSON of ``gearsym check --format json`` (plain Python, null for inf/nan)."""
        return jsonable(self.as_json())
