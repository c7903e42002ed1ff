"""The terms every run has: the pressure term of the momentum equation and the XSPH drift.

Written, like every component's physics, as :class:`~pysph_lite.pipeline.terms.Term`
functions (see that module for the signatures).
"""

from __future__ import annotations

from .errors import ConfigurationError
from .pipeline.terms import Term


def pressure_begin(i, P, prm, acc):
    P.p_rho2[i] = P.p[i] / (P.rho[i] * P.rho[i])


def pressure_pair(i, j, dx, r, W, F, P, prm, acc):
    """``-Σ_b m_b (p_a/ρ_a² + p_b/ρ_b²) ∇_a W_ab``, the pressure term of eq. (12)."""
    c = (P.p_rho2[i] + P.p_rho2[j]) * F
    ci = P.m[j] * c
    cj = P.m[i] * c
    for k in range(len(dx)):
        P.a[i, k] -= ci * dx[k]
        P.a[j, k] += cj * dx[k]


def pressure_tic_pair(i, j, dx, r, W, F, P, prm, acc):
    """The pressure term with tensile-instability control: eq. (12)'s sum on a particle whose
    pressure is >= 0, and on one whose pressure is negative the difference form
    ``-Σ_b m_b (p_b - p_a)/(ρ_a ρ_b) ∇_a W_ab``, which a uniform pressure does not enter."""
    c = (P.p_rho2[i] + P.p_rho2[j]) * F
    ci = P.m[j] * c
    cj = P.m[i] * c
    if P.p[i] < 0.0 or P.p[j] < 0.0:
        # the sum with p < 0 pulls neighbours together (the tensile instability)
        diff = (P.p[j] - P.p[i]) / (P.rho[i] * P.rho[j]) * F
        if P.p[i] < 0.0:
            ci = P.m[j] * diff
        if P.p[j] < 0.0:
            cj = -P.m[i] * diff
    for k in range(len(dx)):
        P.a[i, k] -= ci * dx[k]
        P.a[j, k] += cj * dx[k]


def xsph_pair(i, j, dx, r, W, F, P, prm, acc):
    """``-ε Σ_b (m_b/ρ_b) v_ab W_ab`` added to the drift velocity (eq. 20)."""
    ci = prm[0] * P.V[j] * W
    cj = prm[0] * P.V[i] * W
    for k in range(len(dx)):
        dv = P.v[j, k] - P.v[i, k]
        P.u[i, k] += ci * dv
        P.u[j, k] -= cj * dv


def body_force_end(i, P, prm, acc):
    """Closes the force phase: the body force on fluid particles, nothing on virtual ones."""
    if P.fluid[i]:
        for k in range(P.a.shape[1]):
            P.a[i, k] += prm[k]
    else:
        for k in range(P.a.shape[1]):
            P.a[i, k] = 0.0


def virtual_rate_end(i, P, prm, acc):
    """Closes the density phase: virtual particles' dρ/dt is zero."""
    if not P.fluid[i]:
        P.drho[i] = 0.0


def virtual_drift_end(i, P, prm, acc):
    """Closes the drift phase: virtual particles' drift is zero (walls then set theirs)."""
    if not P.fluid[i]:
        for k in range(P.u.shape[1]):
            P.u[i, k] = 0.0


def closing_terms(body_force: object) -> dict[str, Term]:
    """The per-particle work that ends each phase, by phase."""
    return {
        "density": Term("virtual particles' dρ/dt = 0", "density", end=virtual_rate_end,
                        targets="all"),
        "force": Term("body force", "force", end=body_force_end, targets="all",
                      params=tuple(float(f) for f in body_force)),  # type: ignore[union-attr]
        "drift": Term("virtual particles' drift = 0", "drift", end=virtual_drift_end,
                      targets="all"),
    }


#: The forms of the pressure term (:attr:`~pysph_lite.simulation.Simulation.pressure_form`).
PRESSURE_FORMS: tuple[str, ...] = ("symmetric", "tensile_control")


def pressure_term(form: str = "symmetric") -> Term:
    """The pressure term of eq. (12) (force phase): ``"symmetric"``, as written there, or
    ``"tensile_control"``, the difference form on particles of negative pressure (the
    tensile-instability control of Sun et al. 2017's δ⁺-SPH), which lets a run do without
    the background pressure that otherwise keeps p >= 0."""
    if form not in PRESSURE_FORMS:
        raise ConfigurationError(
            f"pressure_form must be one of {', '.join(PRESSURE_FORMS)}, got {form!r}")
    pair = pressure_pair if form == "symmetric" else pressure_tic_pair
    return Term("pressure gradient", "force", begin=pressure_begin, pair=pair,
                targets="all", fields={"p_rho2": ("n",)})


def xsph_term(eps: float) -> Term:
    """XSPH with coefficient ``eps`` (drift phase, eq. 20)."""
    return Term("XSPH", "drift", pair=xsph_pair, params=(eps,))


__all__ = ["PRESSURE_FORMS", "closing_terms", "pressure_term", "xsph_term"]
