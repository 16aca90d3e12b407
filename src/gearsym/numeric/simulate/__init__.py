"""Forward simulation of one gearshift: the hybrid stick/slip driveline, integrated in time.

An independent check on the no-jerk inverse solutions of :mod:`gearsym.numeric.trajectory`.
Where the trajectory prescribes the no-jerk motion and solves for the torques, this package
takes the torques (motor command, element capacities) as functions of time and integrates
the motion.

Model (SI units throughout):

* transmission: the reduced two-degree-of-freedom C-form of the shift (``sh.consts``)::

      I_in  w_in'  = C1 X + C2 Y + C3 T_A + C4 T_B
      I_out w_out' = C5 X + C6 Y + C7 T_A + C8 T_B
      X = T_m - d11 w_in - d12 w_out,   Y = -T_s/F - d21 w_in - d22 w_out

* wheel side: the compliant driveline of the paper's Eq:gen2-3, with the final drive ``F``
  between the output shaft and the wheels::

      T_s    = k (theta_out/F - theta_v) + d (w_out/F - w_v)      (shaft torque at the wheel)
      I_v w_v' = -T_v(v) + T_s,   I_v = m r_w^2,   v = r_w w_v

  ``T_v`` is the generated road load ``gearsym.generated.vehicle.road_load`` (Eq:forces) at
  the current speed, not frozen at the start speed (sampled once into its quadratic in v,
  which is exact and checked); ``simulate(..., road_speed=v0)`` holds it at its value at
  ``v0`` instead, as Definition 1 does (the replay of a verdict's witness).

* states: ``w_in``, ``w_out``, the twist ``theta_out/F - theta_v`` and ``w_v``, plus five
  quadratures (motor work, viscous losses, the two elements' dissipation, road-load work).

* shift elements (docs/topology-format.md, "Shift elements"): slip ``s = omega_a - omega_b``,
  here ``s_A = k_A (w_in - r_A w_out)`` and ``s_B = k_B (w_in - r_B w_out)``; torque ``T``
  acting ``-T`` on ``a`` and ``+T`` on ``b``. Each element is in one mode:

  - ``"stuck"``: ``s = 0``; the element torque is the reaction that keeps it so, found by
    solving the two C-form equations with ``w_in' = r w_out'`` for (``w_out'``, ``T``);
  - ``"slip+"`` / ``"slip-"`` (friction): ``T = cap(t) * (+1 / -1)``, the sign of the slip;
  - ``"free"`` (one-way, ``s < 0``): ``T = 0``.

  Switching is by ``scipy.integrate.solve_ivp`` events. A slipping element whose slip reaches
  zero tries to stick: a friction element sticks if the reaction needed is within its
  capacity (else it slips on in the other direction), a one-way element if the reaction is
  ``>= 0``. A stuck friction element breaks loose when ``|reaction|`` exceeds its capacity
  (slipping in the direction of the reaction), a one-way element when the reaction would go
  negative (it freewheels). Both elements stuck at once (a tie-up, possible only at
  standstill) is not modelled and raises ``ValueError``.

* motor: the command ``T_m_command(t)`` is clipped to ``[-T_max, T_avail(w_in)]`` with
  ``T_avail(w) = min(T_max, P_max / w)`` (``T_max`` for ``w <= 0``); ``clipped`` records
  the samples where the applied torque differs from the command.

Jerk is computed from the state derivatives, not by differencing:
``jerk = r_w (T_s' - dT_v/dv v') / I_v`` with ``T_s' = k (w_out/F - w_v) + d (w_out'/F -
w_v')``, so it is exact at every sample; with the damper ``d`` it is finite but jumps wherever
``w_out'`` jumps (element switches, input steps).

The package's modules follow its jobs: :mod:`.model` the hybrid model (right-hand side,
element torques and reactions, inputs, road load), :mod:`.events` the event machine (element
modes, switching and the segment-wise integration), :mod:`.result` the sampled trajectory and
:mod:`.drivability` the drivability and wear metrics.
"""

from .drivability import metrics
from .events import simulate
from .model import FREE, SLIP_NEG, SLIP_POS, STUCK, Input, no_jerk_initial_state, road_quadratic
from .result import SimResult, Switch

__all__ = ["FREE", "SLIP_NEG", "SLIP_POS", "STUCK", "Input", "SimResult", "Switch", "metrics",
           "no_jerk_initial_state", "road_quadratic", "simulate"]
