"""The paper's printed planetary adaptations against gearsym's derivation (docs/theorems.md).

Section 4.2.3 prints tau = (C2 - C4 C6/C8)(c_o w_out + T_o/I_F) + (C4/C8) I_out w_out''. The
derivation (eliminate T_2 from Eq:DBTcom1-2 with T_1 = 0) gives -(C4/C8) I_out w_out''. The dct
decides: tau must be the gear-2 clutch torque of Theorem 3's proof, from Eq:dct2 with T_1 = 0.
"""

from __future__ import annotations

import sympy as sp

from gearsym.symbolic import theorems as T

c_o, i1, i2 = sp.symbols("c_o i1 i2", positive=True)
I_out_dct = sp.Symbol("I_out", positive=True)


def _gamma_kappa():
    C1, C4, C5, C8, C2, C6 = T.C1, T.C4, T.C5, T.C8, T.C2, T.C6
    return C1 - C4 * C5 / C8, C2 - C4 * C6 / C8


def _tau(sign: int) -> sp.Expr:
    _, kappa = _gamma_kappa()
    return (kappa * (T.d22 * T.w_out + T.T_o / T.F)
            + sign * (T.C4 / T.C8) * T.I_out * T.dw_out)


def _residual(tau: sp.Expr) -> sp.Expr:
    """I_in w_in' (derived, T_A = 0) minus the paper's form gamma (T_m - c w_in) - tau."""
    gamma, _ = _gamma_kappa()
    derived = T.I_in * T.theorems().released_A["dw_in"]
    paper_form = gamma * (T.T_m - T.d11 * T.w_in) - tau
    only_diagonal_damping = {T.d12: 0, T.d21: 0}
    return sp.simplify((derived - paper_form).xreplace(only_diagonal_damping))


def test_derived_tau_has_minus_sign():
    assert _residual(_tau(-1)) == 0


def test_printed_tau_is_off_by_the_inertia_term():
    assert _residual(_tau(+1)) != 0
    # ... and only by twice that term:
    expected = sp.simplify(2 * (T.C4 / T.C8) * T.I_out * T.dw_out)
    assert sp.simplify(_residual(_tau(+1)) - expected) == 0


def test_dct_tau_is_gear_two_clutch_torque():
    # dct C-form (paper Eq:dct1-2, transcribed): C1=1, C2=0, C3=C4=-1, C5=0, C6=1, C7=i1, C8=i2.
    dct = {T.C1: 1, T.C2: 0, T.C3: -1, T.C4: -1, T.C5: 0, T.C6: 1, T.C7: i1, T.C8: i2,
           T.F: 1, T.d22: c_o, T.I_out: I_out_dct}
    # Theorem 3's proof: T_2 from Eq:dct2 with T_1 = 0.
    T_2 = (I_out_dct * T.dw_out + c_o * T.w_out + T.T_o) / i2
    assert sp.simplify(_tau(-1).xreplace(dct) - T_2) == 0
    assert sp.simplify(_tau(+1).xreplace(dct) - T_2) != 0
