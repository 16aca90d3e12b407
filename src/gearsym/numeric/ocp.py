"""The optimal-control oracle (issue 16, item 2): direct collocation of one shift on the
generated C-form model, solved by CasADi's IPOPT, independent of the theorems.

What it is written from, and only from:

- the C-form of the shift (``gearsym.generated.cform.residuals_affine``: the two reduced
  equations ``I_in w_in' = C1 X + C2 Y + C3 T_A + C4 T_B`` and
  ``I_out w_out' = C5 X + C6 Y + C7 T_A + C8 T_B`` as exact affine gains) and the shift's
  constants ``r_A``, ``r_B``, ``k_A``, ``k_B`` (slip of element e: ``k_e (w_in - r_e w_out)``);
- Definition 1's no-jerk output trajectory (Eq:tpoutt): ``w_out(t) = w_out0 + a_out t`` with
  the wheel load ``T_o`` constant, so the output equation becomes an algebraic constraint at
  every node;
- the motor: ``|T_m| <= T_max``, ``|T_m w_in| <= P_max`` (so ``T_avail(w) = min(T_max,
  P_max / w)``, for driving and braking alike) and ``|w_in| <= w_max``;
- each element's law (docs/topology-format.md, "one sign convention"): a friction element
  that slips carries a torque of the sign of its slip (Eq:T1), a stuck one any reaction; a
  one-way element carries ``T >= 0`` only at zero slip and freewheels (``T = 0``) at negative
  slip (Eq:torqueOWC); a friction element's torque changes at most at ``dTdt_max``;
- the phase order of the shift and its end locked in gear B with a short hold.

Nothing here calls the theorem modules: the oracle is the independent check of their
verdicts. IPOPT is a local solver: a witness it returns is a no-jerk shift (checked again
after the solve, at every node, to the tolerances in :data:`TOL`), but "none found" is
evidence, not proof.

CasADi is an optional dependency (``pip install 'gearsym[ocp]'``); :func:`casadi` says how
to install it when it is absent. The numeric path does not import SymPy.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from ..errors import GearsymError
from ..generated import cform
from .adapters import call
from .types import DEFAULT_DTDT_MAX, DEFAULT_TRANSFER_TIME, Motor, Scenario, Shift, Verdict

#: Tolerances of the check after the solve, relative to the scales of each constraint
#: (speeds to ``w_scale``, torques to ``T_scale``, power to ``P_max``): a point IPOPT
#: accepts but that misses any constraint by more than this is reported as none found.
TOL = 1e-6
#: Longest speed phase (upshift), pre-phase (downshift) and inertia phase, s, unless the
#: caller bounds the inertia phase (``max_sync_time``).
SPEED_PHASE_MAX = 2.0
PRE_PHASE_MAX = 0.5
INERTIA_PHASE_MAX = 5.0
INERTIA_PHASE_MIN = 1e-3
HOLD = 0.05  # s, the hold locked in gear B at the end
NV = 6  # unknowns a node: w_in, T_m, T_A, T_B (scaled) and the output residual's two parts
#: The power limit at the midpoint of every node step, a fraction of ``P_max``: a margin for
#: the replay's speed, which differs from the collocation's by up to about 1e-5 relative.
POWER_MID = 1 - 2e-5
PENALTY = 1e3
#: The inertia phase's first node step, a fraction of its duration: the motor torque steps
#: there, and in a coupled model (C5 != 0) an element's torque must follow it at dTdt_max; a
#: uniform step (a tenth of a second) would spread that ramp over it, slower than any real
#: element and enough to lose a synchronisation that only just catches gear B's speed.
FIRST_STEP = 1e-3  # weight of the output residual (exact penalty: zero wherever it can be)

INSTALL = ("the optimal-control oracle (--method ocp) needs CasADi with its IPOPT, an "
           "optional extra: pip install 'gearsym[ocp]' (or pip install casadi).")


def casadi():
    """The ``casadi`` module, or a :class:`GearsymError` that says how to install it."""
    try:
        import casadi as ca
    except ImportError:
        raise GearsymError(INSTALL) from None
    return ca


def available() -> bool:
    """Whether CasADi (and so the oracle) is installed."""
    try:
        casadi()
    except GearsymError:
        return False
    return True


# ------------------------------------------------------------------ formulation
@dataclass(frozen=True)
class Phase:
    """One phase: the mode of each element (``slip``: slips in its phase direction, or is
    stuck, by its law; ``stuck``; ``open``: carries no torque), the number of nodes, the
    duration's bounds (None: set per call) and what must hold at its end."""

    name: str
    A: str
    B: str
    nodes: int
    end: tuple[str, ...] = ()
    first: float = 0.0  # the first node step, a fraction of the phase (0: a uniform grid)

    def grid(self) -> np.ndarray:
        """The nodes' times as fractions of the phase: uniform, or a short first step (where
        the motor torque steps at the phase's start and, in a coupled model, an element's
        rate-limited torque must follow within about a millisecond) then uniform."""
        if not self.first:
            return np.linspace(0.0, 1.0, self.nodes)
        return np.concatenate(([0.0], np.linspace(self.first, 1.0, self.nodes - 1)))


# torque first (a power-on upshift, a braking downshift) and inertia first (a power-on
# downshift, a braking upshift); see torque_first
UPSHIFT = (Phase("speed phase", "slip", "open", 8),
           Phase("torque transfer", "slip", "slip", 10, ("T_A = 0",)),
           Phase("inertia phase", "open", "slip", 14, ("slip_B = 0",), FIRST_STEP),
           Phase("hold in gear B", "open", "stuck", 3))
DOWNSHIFT = (Phase("hold in gear A", "stuck", "slip", 5),
             Phase("inertia phase", "slip", "slip", 16, ("slip_B = 0",), FIRST_STEP),
             Phase("torque transfer", "slip", "stuck", 10, ("T_A = 0",)),
             Phase("hold in gear B", "open", "stuck", 3))

# Parameters of the NLP, in order (gains of the C-form, the shift, the scenario, the limits,
# the phase directions and the scales).
_GAINS = ("input/w_in", "input/dw_in", "input/w_out", "input/T_m", "input/T_o", "input/T_A",
          "input/T_B", "output/w_in", "output/w_out", "output/dw_out", "output/T_m",
          "output/T_o", "output/T_A", "output/T_B")
PARAMS = (*_GAINS, "r_A", "r_B", "k_A", "k_B", "w_out0", "a_out", "T_o", "T_A0", "P_max",
           "T_max", "w_max", "dTdt_max", "sigma_A", "sigma_B", "w_scale", "T_scale")


def torque_first(sh: Shift, sc: Scenario) -> bool:
    """Whether the torque transfer comes before the inertia phase. The off-going element can
    carry its gear-A torque (sign of ``T_A0``) while slipping only in the direction of that
    sign (Eq:T1). Where that is the way the input must move to reach gear B's speed (a
    power-on downshift, a braking upshift), it carries the torque through the inertia phase
    and hands it over after synchronisation; otherwise (a power-on upshift, a braking
    downshift) it hands it over first, to an on-coming element that slips the same way."""
    c = sh.consts
    sign_A = 1.0 if sc.T_A0 >= 0 else -1.0
    return not sign_A * c["k_A"] * (c["r_B"] - c["r_A"]) * sc.w_out0 > 0


def phases_of(sh: Shift, sc: Scenario, refine: int = 1) -> tuple[Phase, ...]:
    """The phase order of the shift (docs/certify.md): torque first (:func:`torque_first`)
    is an optional speed phase, the torque transfer, the inertia phase and a hold in gear B
    (no speed phase off a one-way element, whose motor speed cannot leave gear A's while it
    carries torque); inertia first is an optional hold in gear A, the inertia phase, the
    torque transfer and a hold in gear B."""
    if torque_first(sh, sc):
        phases = UPSHIFT[1:] if sh.off_one_way else UPSHIFT
    else:
        phases = DOWNSHIFT
    if refine == 1:
        return phases
    return tuple(Phase(p.name, p.A, p.B, (p.nodes - 1) * refine + 1, p.end, p.first)
                 for p in phases)


def element_mode(mode: str, element: str, one_way: bool) -> str:
    """A one-way element cannot slip while carrying torque: where the phase lets an element
    slip, the off-going one-way element stays stuck and the on-coming one freewheels."""
    if one_way and mode == "slip":
        return "stuck" if element == "A" else "open"
    return mode


@dataclass
class Problem:
    """The NLP of one phase structure: the CasADi solver, its constraint bounds and labels,
    and the layout of the unknowns."""

    solver: object
    g_fun: object
    lbg: np.ndarray
    ubg: np.ndarray
    labels: list
    phases: tuple[Phase, ...]
    offsets: list  # index of each phase's duration; its nodes follow (NV unknowns each)
    n_x: int
    out_rows: np.ndarray


def element_laws(add, p: dict, e: str, mode: str, one_way: bool, Te, w, w_out, dw, dw_out,
                 ws: float, Ts: float, where: tuple) -> None:
    """Element ``e``'s law at one node, through ``add(expr, lo, hi, label)``: stuck (zero
    slip and slip acceleration; a one-way element carries T >= 0), open (T = 0; a one-way
    element freewheels only at negative slip) or slipping in the direction sigma with a
    torque of that sign (Eq:T1)."""
    ca = casadi()
    r, kg, sig = p[f"r_{e}"], p[f"k_{e}"], p[f"sigma_{e}"]
    slip = kg * (w - r * w_out)
    if mode == "stuck":
        add(slip / ws, 0, 0, (f"element {e} stuck (zero slip)", "rad/s", "w", *where))
        add(kg * (dw - r * dw_out) / ws, 0, 0,
            (f"element {e} stuck (zero slip acceleration)", "rad/s^2", "w", *where))
        if one_way:
            add(Te / Ts, 0, ca.inf, (f"one-way element {e} carries T >= 0", "N m", "T", *where))
    elif mode == "open":
        add(Te / Ts, 0, 0, (f"element {e} open (T = 0)", "N m", "T", *where))
        if one_way:
            add(slip / ws, -ca.inf, 0, (f"one-way element {e} freewheels only at negative "
                                        "slip", "rad/s", "w", *where))
    else:  # friction, slipping in direction sigma (or stuck)
        add(sig * slip / ws, 0, ca.inf, (f"element {e} slip direction", "rad/s", "w", *where))
        add(sig * Te / Ts, 0, ca.inf,
            (f"element {e} torque of the sign of its slip (Eq:T1)", "N m", "T", *where))


def power_between_nodes(w_a, w_b, T_a, T_b, dw_a, dw_b, h):
    """The motor power at the midpoint of a node step (W): the torque linear between the
    nodes, the speed on the trapezoid's own quadratic (its rates dw_a, dw_b at the nodes).
    A witness is replayed with its torques interpolated linearly, so the power limit at
    the nodes alone lets the product exceed ``P_max`` between them."""
    w_mid = (w_a + w_b) / 2 + h / 8 * (dw_a - dw_b)
    return (T_a + T_b) / 2 * w_mid


@cache
def build_problem(phases: tuple[Phase, ...], one_way_A: bool, one_way_B: bool) -> Problem:
    """Build (once per phase structure and element kinds) the collocation NLP: trapezoidal
    collocation of the input equation, the output equation at every node, the limits and the
    element laws, all in scaled unknowns (speeds / w_scale, torques / T_scale)."""
    ca = casadi()
    P = ca.SX.sym("p", len(PARAMS))
    p = dict(zip(PARAMS, ca.vertsplit(P)))
    ws, Ts = p["w_scale"], p["T_scale"]
    xs, g, lbg, ubg, labels = [], [], [], [], []
    objective = 0
    outs = []

    def add(expr, lo, hi, label):
        g.append(expr)
        lbg.append(lo)
        ubg.append(hi)
        labels.append(label)

    offsets, t_start = [], 0
    prev = None  # (w, T_m, T_A, T_B) at the end of the previous phase
    for ip, ph in enumerate(phases):
        tau = ca.SX.sym(f"tau{ip}")
        offsets.append(sum(x.numel() for x in xs))
        xs.append(tau)
        nodes = []
        for k in range(ph.nodes):
            v = ca.SX.sym(f"x{ip}_{k}", NV)
            xs.append(v)
            nodes.append(v)
        mA = element_mode(ph.A, "A", one_way_A)
        mB = element_mode(ph.B, "B", one_way_B)
        grid = ph.grid()
        hs = [tau * float(b - a) for a, b in zip(grid[:-1], grid[1:])]
        dws = []
        for k, v in enumerate(nodes):
            t = t_start + tau * float(grid[k])
            w, Tm, TA, TB = ws * v[0], Ts * v[1], Ts * v[2], Ts * v[3]
            w_out = p["w_out0"] + p["a_out"] * t
            where = (ph.name, k)
            # the input equation solved for w_in' (the C-form, residual "input" = 0)
            rest = (p["input/w_in"] * w + p["input/w_out"] * w_out + p["input/T_m"] * Tm
                    + p["input/T_o"] * p["T_o"] + p["input/T_A"] * TA + p["input/T_B"] * TB)
            dw = -rest / p["input/dw_in"]
            dws.append(dw)
            # the output equation on the no-jerk trajectory (Definition 1)
            out = (p["output/w_in"] * w + p["output/w_out"] * w_out
                   + p["output/dw_out"] * p["a_out"] + p["output/T_m"] * Tm
                   + p["output/T_o"] * p["T_o"] + p["output/T_A"] * TA
                   + p["output/T_B"] * TB)
            # elastic: e+ - e- is the output equation's residual, driven to zero by an exact
            # (L1) penalty; IPOPT then never meets an infeasible NLP, and a cell without a
            # no-jerk shift ends with a positive residual instead of a restoration failure
            add(out / Ts - (v[4] - v[5]), 0, 0, ("no-jerk output equation", "N m", "T",
                                                  *where))
            outs.append(out / Ts)
            objective += PENALTY * (v[4] + v[5])
            # the motor's power limit, driving and braking
            add(Tm * w / p["P_max"], -1, 1, ("motor power limit", "W", "P", *where))
            for e, m, one_way, Te in (("A", mA, one_way_A, TA), ("B", mB, one_way_B, TB)):
                element_laws(add, p, e, m, one_way, Te, w, w_out, dw, p["a_out"], ws, Ts, where)
        # trapezoidal collocation of the input speed; the clutch torque-rate limit
        for k in range(ph.nodes - 1):
            a, b, h = nodes[k], nodes[k + 1], hs[k]
            add((ws * (b[0] - a[0]) - h / 2 * (dws[k] + dws[k + 1])) / ws, 0, 0,
                ("input equation (collocation)", "rad/s", "w", ph.name, k))
            add(power_between_nodes(ws * a[0], ws * b[0], Ts * a[1], Ts * b[1], dws[k],
                                    dws[k + 1], h) / p["P_max"], -POWER_MID, POWER_MID,
                ("motor power limit (between nodes)", "W", "P", ph.name, k))
            for j, e, one_way in ((2, "A", one_way_A), (3, "B", one_way_B)):
                if not one_way:
                    step = (b[j] - a[j]) * Ts
                    label = (f"element {e} torque-rate limit (excess over one step)", "N m",
                             "T", ph.name, k)
                    add((step - p["dTdt_max"] * h) / Ts, -ca.inf, 0, label)
                    add((step + p["dTdt_max"] * h) / Ts, 0, ca.inf, label)
            objective += sum((b[j] - a[j]) ** 2 for j in (1, 2, 3))
        # continuity with the previous phase: speed, and each friction element's torque
        first = nodes[0]
        if prev is None:
            add(first[0] - p["r_A"] * p["w_out0"] / ws, 0, 0,
                ("start in gear A", "rad/s", "w", ph.name, 0))
            if not one_way_A:
                add(first[2] - p["T_A0"] / Ts, 0, 0,
                    ("element A starts at its gear-A torque", "N m", "T", ph.name, 0))
            if not one_way_B:
                add(first[3], 0, 0, ("element B starts open", "N m", "T", ph.name, 0))
        else:
            add(first[0] - prev[0], 0, 0, ("speed continuity", "rad/s", "w", ph.name, 0))
            for j, one_way in ((2, one_way_A), (3, one_way_B)):
                if not one_way:
                    add(first[j] - prev[j], 0, 0,
                        ("element torque continuity", "N m", "T", ph.name, 0))
        last = nodes[-1]
        t_end = t_start + tau
        for cond in ph.end:
            if cond == "T_A = 0":
                add(last[2], 0, 0, ("element A released at the end of the " + ph.name, "N m",
                                    "T", ph.name, ph.nodes - 1))
            else:
                slip_B = p["k_B"] * (ws * last[0] - p["r_B"] * (p["w_out0"]
                                                                 + p["a_out"] * t_end))
                add(slip_B / ws, 0, 0, ("synchronised with gear B at the end of the "
                                        + ph.name, "rad/s", "w", ph.name, ph.nodes - 1))
        prev = last
        t_start = t_end
        objective += 1e-2 * tau
    x = ca.vertcat(*xs)
    gv = ca.vertcat(*g)
    nlp = {"x": x, "p": P, "f": objective, "g": gv}
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.max_iter": 150, "ipopt.tol": 1e-9, "ipopt.constr_viol_tol": 1e-9,
            "ipopt.acceptable_tol": 1e-6, "ipopt.acceptable_constr_viol_tol": 1e-8,
            "ipopt.mu_strategy": "adaptive"}
    solver = ca.nlpsol("gearsym_ocp", "ipopt", nlp, opts)
    g_fun = ca.Function("g", [x, P], [gv, ca.vertcat(*outs)])
    out_rows = np.array([i for i, lab in enumerate(labels)
                         if lab[0] == "no-jerk output equation"])
    return Problem(solver, g_fun, np.array(lbg, float), np.array(ubg, float), labels, phases,
                    offsets, int(x.numel()), out_rows)


# ------------------------------------------------------------------ solving
@dataclass
class OcpResult:
    """What the oracle found: ``found`` (a witness that passed the check after the solve),
    IPOPT's ``status``, the witness (phase times and sampled trajectories, SI) or the most
    violated constraint at IPOPT's last point, and ``x`` (to warm-start a neighbour)."""

    found: bool
    status: str
    iterations: int
    solve_time_s: float
    max_violation: float
    worst: dict | None
    witness: dict | None
    x: np.ndarray | None = field(default=None, repr=False)


def parameters(sh: Shift, sc: Scenario, motor: Motor, dTdt_max: float) -> dict[str, float]:
    """The NLP's parameters at one scenario: the C-form's gains (exact, from SymPy), the
    shift's ratios and slip gains, Definition 1's state, the limits, the phase directions
    and the scales."""
    c = sh.consts
    gains = call(cform.residuals_affine, c)
    w_out0, r_A, r_B = sc.w_out0, c["r_A"], c["r_B"]
    if torque_first(sh, sc):  # the off-going torque keeps its gear-A sign while handed over
        sigma_A = 1.0 if sc.T_A0 >= 0 else -1.0
    else:  # it slips the way the input moves, from gear A's speed towards gear B's
        sigma_A = 1.0 if c["k_A"] * (r_B - r_A) * w_out0 >= 0 else -1.0
    sigma_B = 1.0 if c["k_B"] * (r_A - r_B) * w_out0 >= 0 else -1.0  # slip before lock-up
    end_B = call(cform.stuck_B, c, {"w_out": w_out0, "dw_out": sc.a_out, "T_o": sc.T_o})
    T_scale = max(motor.T_max, abs(sc.T_A0), abs(float(end_B["T_B"])), 1.0)
    w_scale = max(abs(r_A * w_out0), abs(r_B * w_out0), 1.0)
    values = {k: float(gains[k]) for k in _GAINS}
    values.update(r_A=r_A, r_B=r_B, k_A=c["k_A"], k_B=c["k_B"], w_out0=w_out0,
                  a_out=sc.a_out, T_o=sc.T_o, T_A0=sc.T_A0, P_max=motor.P_max,
                  T_max=motor.T_max, w_max=motor.w_max, dTdt_max=dTdt_max, sigma_A=sigma_A,
                  sigma_B=sigma_B, w_scale=w_scale, T_scale=T_scale)
    return {k: float(v) for k, v in values.items()}


def duration_bounds(phase: str, t_tr: float, inertia_max: float) -> tuple[float, float]:
    """The least and the largest duration of a phase of the shift (s)."""
    return {"speed phase": (0.0, SPEED_PHASE_MAX), "hold in gear A": (0.0, PRE_PHASE_MAX),
            "torque transfer": (t_tr, t_tr), "inertia phase": (INERTIA_PHASE_MIN, inertia_max),
            "hold in gear B": (HOLD, HOLD)}[phase]


def _bounds(prob: Problem, par: dict, t_tr: float, inertia_max: float):
    """Bounds of the unknowns: each phase's duration, the motor speed and torque limits."""
    ws, Ts = par["w_scale"], par["T_scale"]
    lbx, ubx = np.full(prob.n_x, -np.inf), np.full(prob.n_x, np.inf)
    for ph, off in zip(prob.phases, prob.offsets):
        lbx[off], ubx[off] = duration_bounds(ph.name, t_tr, inertia_max)
        for k in range(ph.nodes):
            i = off + 1 + NV * k
            lbx[i], ubx[i] = -par["w_max"] / ws, par["w_max"] / ws
            lbx[i + 1], ubx[i + 1] = -par["T_max"] / Ts, par["T_max"] / Ts
            lbx[i + 4:i + 6] = 0.0
    return lbx, ubx


def initial_guess(prob: Problem, sh: Shift, sc: Scenario, par: dict, t_tr: float,
           inertia: float = 0.3) -> np.ndarray:
    """A start for IPOPT: the motor speed from gear A's to gear B's over the inertia phase,
    the off-going torque handed over linearly in the transfer, the gear-B values (stuck_B)
    after it; nothing of the theorems' constructions."""
    c = sh.consts
    ws, Ts = par["w_scale"], par["T_scale"]
    end_B = call(cform.stuck_B, c, {"w_out": sc.w_out0, "dw_out": sc.a_out, "T_o": sc.T_o})
    T_mB, T_B1 = float(end_B["T_m"]), float(end_B["T_B"])
    dur = {"speed phase": 0.05, "hold in gear A": 0.0, "torque transfer": t_tr,
           "inertia phase": inertia, "hold in gear B": HOLD}
    x = np.zeros(prob.n_x)
    t0 = 0.0
    transferred = False
    synced = False
    for ph, off in zip(prob.phases, prob.offsets):
        tau = dur[ph.name]
        x[off] = tau
        for k, s in enumerate(ph.grid()):
            w_out = sc.w_out0 + sc.a_out * (t0 + s * tau)
            r = c["r_B"] if synced else c["r_A"]
            if ph.name == "inertia phase":
                r = c["r_A"] + (c["r_B"] - c["r_A"]) * s
            if ph.name == "torque transfer":
                TA, TB, Tm = (1 - s) * sc.T_A0, s * T_B1, sc.T_m0 + s * (T_mB - sc.T_m0)
            elif transferred:
                TA, TB, Tm = 0.0, T_B1, T_mB
            else:
                TA, TB, Tm = sc.T_A0, 0.0, sc.T_m0
            i = off + 1 + NV * k
            x[i:i + 4] = (r * w_out / ws, Tm / Ts, TA / Ts, TB / Ts)
        transferred = transferred or ph.name == "torque transfer"
        synced = synced or ph.name == "inertia phase"
        t0 += tau
    return x


def solve(sh: Shift, sc: Scenario, motor: Motor, t_tr: float = DEFAULT_TRANSFER_TIME,
          dTdt_max: float = DEFAULT_DTDT_MAX, max_sync_time: float | None = None,
          x0: np.ndarray | None = None, refine: int = 1) -> OcpResult:
    """Search a no-jerk shift of ``sh`` in ``sc`` under the motor's and elements' limits by
    direct collocation (IPOPT); ``x0`` warm-starts it (a neighbour's ``OcpResult.x``). The
    inertia phase lasts at most ``max_sync_time`` (default :data:`INERTIA_PHASE_MAX`);
    ``refine`` multiplies the number of node steps of every phase."""
    casadi()  # a clear message when the extra is not installed
    w_in0 = sh.consts["r_A"] * sc.w_out0
    if abs(w_in0) > motor.w_max or abs(sc.T_m0) > motor.T_avail(abs(w_in0)) * (1 + 1e-9):
        what = ("speed" if abs(w_in0) > motor.w_max else "torque or power")
        return OcpResult(False, "not started", 0, 0.0, math.inf,
                         {"constraint": f"motor {what} limit before the shift", "phase": "",
                          "time_s": 0.0, "by": None, "unit": ""}, None)
    phases = phases_of(sh, sc, refine)
    prob = build_problem(phases, sh.off_one_way, sh.on_one_way)
    par = parameters(sh, sc, motor, dTdt_max)
    pv = np.array([par[k] for k in PARAMS])
    lbx, ubx = _bounds(prob, par, t_tr, max_sync_time or INERTIA_PHASE_MAX)
    # a warm start, then a cold one; without a warm start, cold ones with a short and a long
    # inertia phase (two local searches at most)
    starts = [np.clip(x0, lbx, ubx)] if x0 is not None else []
    starts += [initial_guess(prob, sh, sc, par, t_tr, inertia) for inertia in (0.3, 1.5)]
    starts = starts[:2]
    elapsed, iterations, best = 0.0, 0, None
    for start in starts:
        t = time.perf_counter()
        sol = prob.solver(x0=start, p=pv, lbx=lbx, ubx=ubx, lbg=prob.lbg, ubg=prob.ubg)
        elapsed += time.perf_counter() - t
        stats = prob.solver.stats()
        iterations += int(stats.get("iter_count", 0))
        status = str(stats.get("return_status", "unknown"))
        x = np.array(sol["x"]).ravel()
        gv, outs = (np.array(a).ravel() for a in prob.g_fun(x, pv))
        viol = np.maximum(prob.lbg - gv, gv - prob.ubg)
        viol = np.where(np.isfinite(viol), viol, 0.0)  # rows are relative to their scales
        viol[prob.out_rows] = np.abs(outs)  # the output equation without its elastic part
        box = np.maximum(np.maximum(lbx - x, x - ubx), 0.0)
        max_rel = float(max(viol.max(initial=0.0), box.max(initial=0.0)))
        # a point within TOL of every constraint is a witness whatever IPOPT's status: the
        # objective only steers the search (a braking downshift that waits at the motor's
        # speed limit can end at the iteration limit 1e-9 from feasible, zf8hp 2:1)
        ok = max_rel <= TOL
        if best is None or ok or max_rel < best[3]:
            best = (ok, status, x, max_rel, viol)
        if ok:
            break
    ok, status, x, max_rel, viol = best
    worst = None if ok else _explain(prob, x, int(np.argmax(viol)), float(viol.max()), par)
    witness = _witness(prob, x, sh, sc, par) if ok else None
    return OcpResult(ok, status, iterations, elapsed, max_rel, worst, witness, x)


def _time_of(prob: Problem, x: np.ndarray, phase: str, k: int) -> float:
    t0 = 0.0
    for ph, off in zip(prob.phases, prob.offsets):
        if ph.name == phase:
            return t0 + x[off] * float(ph.grid()[k])
        t0 += x[off]
    return float("nan")


def _explain(prob: Problem, x: np.ndarray, i: int, by: float, par: dict) -> dict:
    """The most violated constraint at IPOPT's last point, in words and SI."""
    name, unit, key, phase, k = prob.labels[i]
    scale = {"T": par["T_scale"], "w": par["w_scale"], "P": par["P_max"]}[key]
    return {"constraint": name, "phase": phase, "time_s": _time_of(prob, x, phase, k),
            "by": by * scale, "unit": unit}


def _witness(prob: Problem, x: np.ndarray, sh: Shift, sc: Scenario, par: dict) -> dict:
    """The oracle's actuation, SI: each phase's start and end, and at every node the time,
    motor torque and speed, both element torques and slips and the output speed."""
    ws, Ts = par["w_scale"], par["T_scale"]
    phases, rows = [], {k: [] for k in ("t_s", "motor_torque_Nm", "motor_speed_rad_s",
                                        "T_A_Nm", "T_B_Nm", "output_speed_rad_s",
                                        "slip_A_rad_s", "slip_B_rad_s", "phase")}
    t0 = 0.0
    for ph, off in zip(prob.phases, prob.offsets):
        tau = float(x[off])
        phases.append({"name": ph.name, "start_s": t0, "end_s": t0 + tau})
        for k, s in enumerate(ph.grid()):
            t = t0 + tau * float(s)
            i = off + 1 + NV * k
            w, Tm, TA, TB = x[i:i + 4] * (ws, Ts, Ts, Ts)
            w_out = sc.w_out0 + sc.a_out * t
            for key, value in (("t_s", t), ("motor_torque_Nm", Tm), ("motor_speed_rad_s", w),
                               ("T_A_Nm", TA), ("T_B_Nm", TB), ("output_speed_rad_s", w_out),
                               ("slip_A_rad_s", par["k_A"] * (w - par["r_A"] * w_out)),
                               ("slip_B_rad_s", par["k_B"] * (w - par["r_B"] * w_out))):
                rows[key].append(float(value))
            rows["phase"].append(ph.name)
        t0 += tau
    power = [abs(a * b) for a, b in zip(rows["motor_torque_Nm"], rows["motor_speed_rad_s"])]
    return {"source": "ocp", "elements": {"A": sh.off, "B": sh.on}, "phases": phases,
            "samples": rows, "peak_motor_power_W": max(power),
            "peak_motor_speed_rad_s": max(abs(w) for w in rows["motor_speed_rad_s"]),
            "shift_end_s": phases[-1]["start_s"]}


# ------------------------------------------------------------------ the verdict
def words(r: OcpResult) -> str:
    """Why the oracle found no witness, in words: IPOPT's status and the most violated
    constraint at its last point (or the deviation from Definition 1 it could not remove)."""
    w = r.worst or {}
    if r.status == "not started":
        return f"the scenario is beyond the {w.get('constraint', 'motor limits')}"
    if not w:
        return f"IPOPT returned {r.status}"
    by = w.get("by")
    amount = "" if by is None else f" by {by:.4g} {w['unit']}".rstrip()
    t = w.get("time_s")
    when = "" if t is None or not math.isfinite(t) else f" at t = {t:.3f} s"
    head = f"IPOPT returned {r.status} after {r.iterations} iterations"
    if w["constraint"] == "no-jerk output equation":
        return (f"{head}; the closest it came to a no-jerk shift within every limit still "
                f"misses Definition 1's output equation by {by:.4g} N m (output-shaft "
                f"torque) in the {w['phase']}{when}")
    return f"{head}; at its last point the most violated constraint is '{w['constraint']}' " \
           f"in the {w['phase']}{when}{amount}"


def verdict(sh: Shift, sc: Scenario, motor: Motor, theorem: Verdict,
            t_tr: float = DEFAULT_TRANSFER_TIME, dTdt_max: float = DEFAULT_DTDT_MAX,
            max_sync_time: float | None = None, x0: np.ndarray | None = None) -> Verdict:
    """The oracle's verdict on a scenario, beside the theorem's (``theorem``, a verdict of
    :func:`gearsym.numeric.check.check`, kept in ``theorem_feasible``/``theorem_reason``)."""
    r = solve(sh, sc, motor, t_tr, dTdt_max, max_sync_time, x0)
    v = Verdict(theorem.architecture, theorem.shift, r.found, theorem.theorem, "",
                {}, dict(theorem.conditions))
    if r.found:
        ends = ", ".join(f"{p['name']} {p['start_s']:.3f}-{p['end_s']:.3f} s"
                         for p in r.witness["phases"])
        v.reason = (f"the optimal-control oracle found a no-jerk shift within every limit "
                    f"({ends}); peak motor power {r.witness['peak_motor_power_W'] / 1e3:.1f} kW.")
    else:
        v.reason = (f"the optimal-control oracle found no no-jerk shift: {words(r)}. IPOPT is "
                    "local, so this is evidence, not proof, that none exists.")
    v.values = {"method": "ocp", "theorem_feasible": theorem.feasible,
                "theorem_reason": theorem.reason, "witness": r.witness,
                "ocp": {"status": r.status, "iterations": r.iterations,
                        "solve_time_s": r.solve_time_s, "max_violation": r.max_violation,
                        "most_violated": r.worst, "tolerance": TOL},
                "scenario": theorem.values.get("scenario")}
    return v


METHODS = ("theorem", "ocp", "auto")


def decide(sh: Shift, sc: Scenario, motor: Motor, theorem: Verdict, method: str,
           t_tr: float = DEFAULT_TRANSFER_TIME, dTdt_max: float = DEFAULT_DTDT_MAX,
           max_sync_time: float | None = None) -> Verdict:
    """The verdict by ``method``: ``theorem`` (the theorem's, unchanged), ``ocp`` (the
    oracle's, beside the theorem's) or ``auto`` (the theorem's where it gives one, the
    oracle's where no theorem applies); ``values["method"]`` says which decided."""
    if method not in METHODS:
        raise GearsymError(f"--method {method!r}: expected one of {', '.join(METHODS)}.")
    if method == "theorem":
        return theorem
    if method == "auto" and theorem.feasible is not None:
        theorem.values = {"method": "theorem", **theorem.values}
        return theorem
    return verdict(sh, sc, motor, theorem, t_tr, dTdt_max, max_sync_time)


def text_lines(v: Verdict) -> list[str]:
    """The oracle's figures for ``gearsym check --method ocp`` (text)."""
    o = v.values["ocp"]
    said = {True: "feasible", False: "NOT feasible", None: "no verdict"}
    th = v.values["theorem_feasible"]
    out = [f"Theorem {v.theorem} says: {said[th]} ({v.values['theorem_reason']})",
           f"IPOPT: {o['status']}, {o['iterations']} iterations, {o['solve_time_s']:.3f} s, "
           f"largest constraint violation {o['max_violation']:.2g} (tolerance {o['tolerance']:g})"]
    w = v.values.get("witness")
    if w:
        for p in w["phases"]:
            out.append(f"{p['name']}: {p['start_s']:.3f} s to {p['end_s']:.3f} s")
        out.append(f"peak motor power: {w['peak_motor_power_W'] / 1e3:.4g} kW; peak motor "
                   f"speed: {w['peak_motor_speed_rad_s']:.4g} rad/s")
    return out


def witness_trajectory(sh: Shift, sc: Scenario, motor: Motor, witness: dict):
    """The oracle's witness as a :class:`gearsym.numeric.trajectory.Trajectory`, so that
    ``gearsym trajectory --method ocp`` writes and draws it like the theorems' trajectories
    (the samples are the collocation nodes; within every limit, so nothing is saturated)."""
    from .trajectory import Trajectory

    s = {k: np.array(v) for k, v in witness["samples"].items()}
    w = s["motor_speed_rad_s"]
    phases = " · ".join(p["name"] for p in witness["phases"])
    return Trajectory("ocp", f"optimal-control oracle: {phases}", sh.arch, sh.name, s["t_s"],
                      s["phase"], w, s["output_speed_rad_s"], s["motor_torque_Nm"],
                      s["T_A_Nm"], s["T_B_Nm"], motor.T_avail(np.abs(w)), sc.T_o,
                      sh.consts["r_A"], sh.consts["r_B"], np.zeros(len(w), bool),
                      {"strategy": "optimal-control oracle (direct collocation, IPOPT)",
                       "phases": witness["phases"]})
