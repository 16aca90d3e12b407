"""The event machine of the simulation: element modes, the events that end a segment, the
switches they cause, and the segment-wise integration (``solve_ivp`` with terminal events)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.integrate import solve_ivp

from ..types import Shift
from ..vehicle import Vehicle
from .model import FREE, N_STATE, QUADRATURES, SLIP_NEG, SLIP_POS, STUCK, Input, Model
from .result import SimResult, Switch, sample

_OTHER = {SLIP_POS: SLIP_NEG, SLIP_NEG: SLIP_POS}
#: the reason of a stick where both slip directions lead back to zero (:func:`_switch`)
HELD = "slip zero: both directions return, stick"


def _capacity_tol(cap: float) -> float:
    """N m by which a stuck friction element's reaction may exceed its capacity (rounding)."""
    return cap * 1e-12 + 1e-12


def mode_events(model: Model, modes: dict[str, str]) -> list:
    """Terminal events of ``modes``, each tagged with (element, what). A stuck element's
    release events are the inequalities :func:`_settle` tests, tolerance included, so that
    one starting at its bound (a capacity that falls from the reaction it equals) is seen
    to cross it."""
    out = []
    for e in "AB":
        if modes[e] == STUCK:
            if model.one_way[e]:
                out.append(_event(lambda t, y, e=e: model.reaction(e, t, y, modes),
                                  -1, e, "release-"))
            else:
                out.append(_event(
                    lambda t, y, e=e: _margin(model, e, t, y, modes, +1), -1, e, "release+"))
                out.append(_event(
                    lambda t, y, e=e: _margin(model, e, t, y, modes, -1), -1, e, "release-"))
        else:
            direction = -1 if modes[e] == SLIP_POS else +1
            out.append(_event(lambda t, y, e=e: model.slip(e, y[0], y[1]),
                              direction, e, "slip zero"))
    return out


def _margin(model: Model, e, t, y, modes, sign):
    # measured from the capacity and its rounding (:func:`_capacity_tol`): a segment that starts
    # with the reaction a rounding above the capacity (the element is kept stuck there)
    # still sees the margin cross zero as the reaction leaves, and releases the element at
    # once (a release ramp from the stuck torque: random topology 4's 3:1, 10 km/h, 10 %)
    cap = model.cap(e, t)
    if math.isinf(cap):
        return 1.0
    return cap + _capacity_tol(cap) - sign * model.reaction(e, t, y, modes)


def _event(fn, direction, element, what):
    fn.terminal = True
    fn.direction = direction
    fn.tag = (element, what)
    return fn


def _parse_stuck(sh: Shift, stuck: Sequence[str]) -> set[str]:
    # the roles "A" and "B" win over element names: the 8HP's elements are named A-E, and
    # its 3:2 shift's on-coming element is "A"
    names = {sh.off: "A", sh.on: "B", "A": "A", "B": "B"}
    out = set()
    for s in stuck:
        if s not in names:
            raise ValueError(f"stuck: unknown element {s!r} (use 'A', 'B', {sh.off!r} or "
                             f"{sh.on!r}).")
        out.add(names[s])
    if len(out) == 2:
        raise ValueError("both shift elements stuck (a tie-up): not modelled.")
    return out


def simulate(sh: Shift, vehicle: Vehicle, motor_torque: Input, capacity_A: Input,
             capacity_B: Input, t_span: tuple[float, float], initial_state: Sequence[float],
             stuck: Sequence[str] = ("A",), *, breaks: Sequence[float] = (), dt: float = 1e-4,
             rtol: float = 1e-9, max_step: float = 1e-3, max_switches: int = 10000,
             road_speed: float | None = None) -> SimResult:
    """Integrate one shift from ``initial_state`` = (w_in, w_out, twist, w_v) over ``t_span``.

    ``motor_torque``, ``capacity_A`` and ``capacity_B`` are functions of time (or constants):
    the motor torque command (N m, clipped to ``[-T_max, T_avail(w_in)]``) and the capacities
    (N m, >= 0; ignored for a one-way element, whose capacity is unlimited in the carrying
    direction). ``stuck`` names the elements stuck at the start ("A"/"B", the roles, which win
    over an element of that name, or the element names); their slip must be zero (to 1e-9
    relative) and is set exactly to zero. Elements not listed slip in the direction of their
    initial slip (a one-way element must not have a positive slip); at zero slip they stick
    if they can, as after a slip-zero event.
    ``breaks`` are times where an input is discontinuous: the integration restarts there and
    the modes are checked again. ``dt`` is the output sampling step, ``max_step`` the largest
    integration step (keep it below the shortest input feature), ``rtol`` the relative
    tolerance of the DOP853 integrator. ``road_speed`` (m/s): hold the road load at its value
    at this vehicle speed (Definition 1's premise, ``T_v`` constant over the shift) instead
    of the current speed's.

    Use :func:`no_jerk_initial_state` for the no-jerk steady state of a scenario in gear A.
    """
    t0, t_end = float(t_span[0]), float(t_span[1])
    if not t_end > t0:
        raise ValueError(f"t_span {t_span!r}: the end must be after the start.")
    model = Model(sh, vehicle, motor_torque, capacity_A, capacity_B, road_speed)
    x0 = np.asarray(initial_state, dtype=float)
    if x0.shape != (N_STATE,) or not np.all(np.isfinite(x0)):
        raise ValueError(f"initial_state {initial_state!r}: expected four finite numbers "
                         "(w_in, w_out, twist, w_v).")
    y = np.concatenate([x0, np.zeros(len(QUADRATURES))])
    model.window = (t0, t0)
    modes = _initial_modes(model, t0, y, _parse_stuck(sh, stuck))
    grid = t0 + dt * np.arange(int(math.floor((t_end - t0) / dt + 1e-9)) + 1)
    cuts = sorted({float(b) for b in breaks if t0 < b < t_end} | {t_end})
    atol = np.array([1e-9, 1e-9, 1e-12, 1e-9] + [1e-6] * len(QUADRATURES))
    segments = []  # (t_start, t_stop, dense, modes, input window)
    switches: list[Switch] = []
    t = t0
    n_switch = 0
    held = None  # a one-way element locked by a stalled event, kept through _settle once
    while t < t_end:
        t_stop = next(b for b in cuts if b > t)
        model.window = (np.nextafter(t, t_stop), np.nextafter(t_stop, t))
        modes = _settle(model, t, y, modes, switches, held)
        held = None
        events = mode_events(model, modes)
        frozen = dict(modes)
        sol = solve_ivp(lambda tt, yy, fm=frozen: model.rhs(tt, yy, fm), (t, t_stop), y,
                        method="DOP853", rtol=rtol, atol=atol, max_step=max_step,
                        events=events, dense_output=True)
        if sol.status < 0:
            raise RuntimeError(f"integration failed at t = {t:g} s: {sol.message}")
        hits = [(te[0], i) for i, te in enumerate(sol.t_events) if len(te)]
        if not hits:
            segments.append((t, t_stop, sol.sol, frozen, model.window))
            t, y = t_stop, sol.y[:, -1].copy()
            continue
        te, i = min(hits)
        y = sol.y_events[i][0].copy()
        segments.append((t, te, sol.sol, frozen, model.window))
        element, what = events[i].tag
        stalled = te <= t
        modes = _switch(model, te, y, modes, element, what, switches, stalled=stalled)
        if stalled and model.one_way[element] and modes[element] == STUCK:
            held = element
        n_switch += 1
        if n_switch > max_switches:
            raise RuntimeError(f"more than {max_switches} element switches (chattering?) "
                               f"by t = {te:g} s.")
        t = te
    return sample(model, segments, grid, switches)


def _initial_modes(model: Model, t0: float, y, stuck: set[str]) -> dict[str, str]:
    """Listed elements stuck (slip set exactly to zero); the others slip in the direction of
    their slip, or, at zero slip, take the mode a slip-zero event would give them."""
    modes: dict[str, str] = {}
    zero = []
    for e in sorted(stuck) + sorted(set("AB") - stuck):
        s = model.slip(e, y[0], y[1])
        scale = 1e-9 * (abs(model.kgain[e]) * (abs(y[0]) + abs(model.r[e] * y[1])) + 1.0)
        if e in stuck:
            if abs(s) > scale:
                raise ValueError(f"element {e} is listed as stuck but slips at {s:g} rad/s.")
            y[0] = model.r[e] * y[1]
            modes[e] = STUCK
        elif model.one_way[e] and s > scale:
            raise ValueError(f"one-way element {e}: initial slip {s:g} rad/s > 0 cannot occur.")
        elif abs(s) <= scale:
            zero.append(e)
            modes[e] = FREE if model.one_way[e] else SLIP_POS  # provisional
        else:
            modes[e] = FREE if model.one_way[e] else (SLIP_POS if s > 0 else SLIP_NEG)
    for e in zero:
        modes = _switch(model, t0, y, modes, e, "slip zero", [])
    return modes


def _settle(model: Model, t, y, modes, switches, held: str | None = None) -> dict[str, str]:
    """Release stuck elements whose reaction is out of bounds at the start of a segment (but
    ``held``, a one-way element just locked by a stalled slip-zero event, :func:`_switch`)."""
    modes = dict(modes)
    for e in "AB":
        if modes[e] != STUCK or e == held or _held_here(switches, t, e):
            continue
        T = model.reaction(e, t, y, modes)
        if model.one_way[e]:
            if T < 0:
                switches.append(Switch(float(t), e, STUCK, FREE, "reaction negative"))
                modes[e] = FREE
        else:
            cap = model.cap(e, t)
            if abs(T) > cap + _capacity_tol(cap):
                new = SLIP_POS if T > 0 else SLIP_NEG
                switches.append(Switch(float(t), e, STUCK, new, "capacity exceeded"))
                modes[e] = new
    return modes


def _switch(model: Model, t, y, modes, e, what, switches, stalled: bool = False
            ) -> dict[str, str]:
    """Apply the transition of element ``e`` after its event ``what`` (y is updated).
    ``stalled``: the event is at the very start of its segment, the slip starting at zero:
    the integrator's first step saw it leave zero the way the mode does not assume."""
    modes = dict(modes)
    old = modes[e]
    if old == STUCK:  # a release event
        if model.one_way[e]:
            new, reason = FREE, "reaction negative"
        else:
            new, reason = (SLIP_POS if what == "release+" else SLIP_NEG), "capacity exceeded"
    else:  # the slip reached zero: try to stick
        other = "B" if e == "A" else "A"
        if modes[other] == STUCK:
            raise ValueError(f"t = {t:g} s: element {e} would stick while {other} is stuck "
                             "(a tie-up, only at standstill): not modelled.")
        T = model.reaction(e, t, y, modes)
        if model.one_way[e]:
            # stalled: the integrator's first step brought the free slip back to zero at
            # once (it cannot pass it), so the element holds, its reaction a rounding below
            # zero (the witness locks it tangentially, at a reaction of zero: freed by
            # that sign, it stalled here 10000 times; random topology 4's 3:1, 30 km/h,
            # 40 %: its one-way clutch at the torque phase, released and at once back)
            if T >= 0:
                new, reason = STUCK, "slip zero: stick"
            else:
                new, reason = (STUCK, HELD) if stalled else (FREE, "slip zero: free")
        elif abs(T) <= model.cap(e, t) * (1 + 1e-12):
            new, reason = STUCK, "slip zero: stick"
        elif stalled and old in _OTHER and _just_reversed(switches, t, e, old):
            # both slip directions lead back to zero at once (the slip just reversed here,
            # and the integrator's first step sent it back): the element torque that holds
            # the slip at zero lies between -cap and +cap (the slip's rate is affine in it),
            # so the element sticks; the capacity, rising from 0, is below the reaction's
            # rounding only at this instant (Theorem 3's lock at gear-B speed, the torque
            # phase's ramp from 0: random topology 13's 2:1, 10 km/h, 0.25 m/s^2)
            new, reason = STUCK, HELD
        elif stalled and old in _OTHER:
            # an element at a capacity and a reaction of zero (an open element whose planned
            # torque has just crossed zero): the reaction's sign is rounding, and choosing by
            # it again would stall here, an event at every restart; the slip goes the other
            # way, as the integrator's step just showed
            new, reason = _OTHER[old], "slip zero: slip reverses"
        else:
            new = SLIP_POS if T > 0 else SLIP_NEG
            reason = "slip zero: slip reverses"
        if new == STUCK:
            y[0] = model.r[e] * y[1]
    if new != old:
        switches.append(Switch(float(t), e, old, new, reason))
    modes[e] = new
    return modes


def _held_here(switches: list[Switch], t, e: str) -> bool:
    """Whether ``e`` stuck at ``t`` because both slip directions returned to zero: its
    reaction may then exceed a capacity still rising from 0 by the plan's rounding for an
    instant, and releasing it there would restart the same ping-pong."""
    last = next((s for s in reversed(switches) if s.element == e), None)
    return last is not None and last.t == float(t) and last.reason == HELD


def _just_reversed(switches: list[Switch], t, e: str, mode: str) -> bool:
    """Whether ``e``'s last switch, at ``t``, was into ``mode`` from the other slip direction
    (a one-way element's into FREE: from STUCK)."""
    last = next((s for s in reversed(switches) if s.element == e), None)
    return (last is not None and last.t == float(t) and last.new == mode
            and last.old == _OTHER.get(mode, STUCK))
