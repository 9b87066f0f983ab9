"""Accuracy of the NROM against the NFOM (paper Sections 5.4-5.7).

tab:romfom (both velocity treatments over U*), tab:basis (mode sets at U*_ref),
the ROM columns of tab:linear with the reduced Hopf points, tab:coupling, and the
Section 5.4 analysis of the voltage deficit (projection of the NFOM cycle, circuit
gains). Every case is the paper's: plunge mounting, chi = 0.2, r = 1, basis at 7.0.
Each study returns plain dicts (the CLI's JSON) with the paper's printed value beside
each computed one where the paper prints it.
"""
from __future__ import annotations

from functools import partial

import numpy as np

from ..linear import flutter_boundary, follow_branch
from ..march.measure import relative_errors
from ..model import Harvester, jacobian, nfom
from ..model.system import XI
from ..model.system import V as V_ROW
from ..paper_values import load
from ..reduction import TREATMENTS, nrom, reduced_jacobian, reduction

CASE = Harvester("plunge", 0.2, 1.0)
U_REF = 7.0
BASIS = "critical,second"
ROMFOM_SPEEDS = (6.2, 6.3, 6.4, 6.6, 6.8, 7.0, 7.25, 7.5, 7.75, 8.0)
BRANCH_SPEEDS = (6.0, 6.2, 6.4, 6.6, 6.8, 7.0, 7.25, 7.5, 7.75, 8.0, 8.25, 8.5)
COUPLING_SPEEDS = (6.2, 6.4, 6.6, 6.8, 7.0, 7.25, 7.5, 7.75, 8.0, 8.25, 8.5)
BASES = ("critical", "critical,second", "critical,flap", "critical,second,flap",
         "critical,electrical", "critical,second,electrical", "critical,second,flap,electrical",
         "full")
NORMALISATION = ("right eigenvectors as LAPACK returns them (unit 2-norm, largest "
                 "component real), left eigenvectors scaled so that Psi^H Phi = I")


def march_all(systems, progress=None, **options):
    """find_lcos on any list of systems: one batched march per state dimension."""
    from ..march.block_march import find_lcos

    results = [None] * len(systems)
    groups: dict[int, list[int]] = {}
    for i, s in enumerate(systems):
        groups.setdefault(s.n, []).append(i)
    done = 0
    for idx in groups.values():
        for i, res in zip(idx, find_lcos([systems[i] for i in idx], **options)):
            results[i] = res
        done += len(idx)
        if progress is not None:
            progress(done, len(systems))
    return results


def _has_cycle(res) -> bool:
    return res is not None and res.status in ("converged", "period-two") and res.alpha_deg is not None


def cycle_errors(rom, fom) -> dict:
    """:func:`~harvester_sim.march.measure.relative_errors` of two block-march results
    (LcoResult), every error None unless both reached a cycle (converged or period-two)."""
    both = _has_cycle(rom) and _has_cycle(fom)
    return relative_errors(rom.as_dict() if both else None, fom.as_dict() if both else None)


def _paper_rows(table: str, key: str = "u_star") -> dict:
    return {float(row[key]) if key == "u_star" else row[key]: row for row in load()[table]["rows"]}


def romfom_table(speeds=ROMFOM_SPEEDS, *, harvester: Harvester = CASE, u_ref: float = U_REF,
                 basis: str = BASIS, progress=None, **options) -> dict:
    """tab:romfom: NFOM and both NROMs at every speed, errors in per cent.

    Parameters
    ----------
    speeds : sequence of float
        The U* of the rows (the paper's by default).
    harvester : Harvester
        The case (the paper's: plunge, chi = 0.2, r = 1).
    u_ref, basis : float, str
        The NROMs' construction point and basis.
    progress : callable, optional
        ``progress(done, total)`` as the marches finish.
    **options
        Options of :func:`~harvester_sim.march.find_lcos`.

    Returns
    -------
    dict
        ``rows``, one per (U*, treatment): u_star, treatment, status (of the NROM),
        nfom_status, alpha_nfom_deg, alpha_deg and period (of the NROM), errors {alpha,
        xi, delta, v, mean_power, period}, paper (the printed errors, where printed).
        ``blocks`` totals the blocks of 1000 tau each model marched over the sweep
        (simulated time, Section 5.5).

    Examples
    --------
    >>> from harvester_sim.studies.romfom import romfom_table
    >>> row = romfom_table(speeds=(7.0,))["rows"][0]
    >>> row["treatment"], round(row["errors"]["v"], 2), row["paper"]["v"]
    ('expand', -21.93, '-21.93')
    """
    speeds = [float(u) for u in speeds]
    systems = [nfom(u, harvester=harvester) for u in speeds]
    for treatment in TREATMENTS:
        systems += [nrom(u, harvester, basis=basis, u_ref=u_ref, treatment=treatment)
                    for u in speeds]
    res = march_all(systems, progress=progress, **options)
    n = len(speeds)
    paper = _paper_rows("tab:romfom")
    rows = []
    for i, u in enumerate(speeds):
        fom = res[i]
        for t, treatment in enumerate(TREATMENTS):
            rom = res[n * (t + 1) + i]
            prow = paper.get(u, {})
            rows.append({"u_star": u, "treatment": treatment, "status": rom.status,
                         "nfom_status": fom.status, "alpha_nfom_deg": fom.alpha_deg,
                         "alpha_deg": rom.alpha_deg, "period": rom.period,
                         "period_nfom": fom.period, "blocks": rom.blocks,
                         "nfom_blocks": fom.blocks, "errors": cycle_errors(rom, fom),
                         "paper": prow.get(treatment), "paper_note": prow.get("note"),
                         "paper_alpha_nfom_deg": prow.get("alpha_nfom_deg")})
    blocks = {"nfom": sum(r.blocks for r in res[:n])}
    for t, treatment in enumerate(TREATMENTS):
        blocks[treatment] = sum(r.blocks for r in res[n * (t + 1):n * (t + 2)])
    return {"u_ref": u_ref, "basis": basis, "rows": rows, "blocks": blocks}


def basis_table(bases=BASES, *, u_star: float = U_REF, harvester: Harvester = CASE,
                u_ref: float = U_REF, progress=None, **options) -> dict:
    """tab:basis: the NROM of each mode set at U*_ref against the NFOM there.

    At U*_ref the two treatments coincide (and so do the cubic conventions); Eq.
    (areproj) is used. Rows: basis, q, status, errors (per cent), paper (printed errors).
    """
    systems = [nfom(u_star, harvester=harvester)]
    systems += [nrom(u_star, harvester, basis=b, u_ref=u_ref, treatment="reproject") for b in bases]
    res = march_all(systems, progress=progress, **options)
    paper = _paper_rows("tab:basis", key="basis")
    rows = []
    for b, s, r in zip(bases, systems[1:], res[1:]):
        prow = paper.get(s.case.basis, {})
        rows.append({"basis": s.case.basis, "q": s.n, "status": r.status,
                     "errors": cycle_errors(r, res[0]), "paper": prow.get("errors"),
                     "paper_q": prow.get("q")})
    return {"u_star": u_star, "u_ref": u_ref, "nfom_status": res[0].status, "rows": rows}


def branch_jacobians(harvester: Harvester = CASE, u_ref: float = U_REF, basis: str = BASIS,
                     order: int = 3) -> dict:
    """The callables U* -> A(U*) of the flutter-branch studies: "fom", "expand" (Eq. (aexp),
    order K) and "reproject" (Eq. (areproj))."""
    return {"fom": partial(jacobian, harvester=harvester),
            "expand": partial(reduced_jacobian, harvester=harvester, basis=basis, u_ref=u_ref,
                              treatment="expand", order=order),
            "reproject": partial(reduced_jacobian, harvester=harvester, basis=basis, u_ref=u_ref,
                                 treatment="reproject")}


def linear_table(speeds=BRANCH_SPEEDS, *, harvester: Harvester = CASE, u_ref: float = U_REF,
                 basis: str = BASIS, orders=(1, 2, 3)) -> dict:
    """tab:linear: growth rate of the flutter branch, FOM and both reduced operators.

    The branch is followed from the least-stable pair at U*_ref (doc/model.md, section 5);
    Hopf points are the lowest zero crossings of max Re eig in the table's range.
    ``order_study`` gives the Eq. (aexp) growth rate at the last speed for each order K.
    """
    speeds = [float(u) for u in speeds]
    jacs = branch_jacobians(harvester, u_ref, basis)
    crit = reduction(harvester, basis=basis, u_ref=u_ref).basis.modes[0].eigenvalue
    rates = {name: follow_branch(jac, u_ref, crit, speeds).real for name, jac in jacs.items()}
    paper = _paper_rows("tab:linear")
    rows = [{"u_star": u, **{name: float(rates[name][i]) for name in jacs},
             "paper": {k: v for k, v in paper.get(u, {}).items() if k != "u_star"}}
            for i, u in enumerate(speeds)]
    lo, hi = min(speeds), max(speeds)
    hopf = {}
    for name, jac in jacs.items():
        point = flutter_boundary(jac, lo, hi)
        hopf[name] = None if point is None else point.u_star
    deviation = {name: float(np.max(np.abs(rates[name] - rates["fom"]))) for name in TREATMENTS}
    u_last = speeds[-1]
    study = {str(k): float(follow_branch(branch_jacobians(harvester, u_ref, basis, k)["expand"],
                                         u_ref, crit, [u_last])[0].real) for k in orders}
    return {"u_ref": u_ref, "basis": basis, "rows": rows, "hopf": hopf,
            "max_abs_deviation": deviation,
            "order_study": {"u_star": u_last, "fom": float(rates["fom"][-1]), "expand": study}}


def coupling_table(speeds=COUPLING_SPEEDS, *, harvester: Harvester = CASE, u_ref: float = U_REF,
                   basis: str = BASIS, order: int = 3, orders=(1, 2, 3)) -> dict:
    """tab:coupling: largest |entry| of A_r(aexp, K) - A_r(areproj) in the retained-mode
    (diagonal) blocks and in the inter-mode blocks, and their ratio.

    The entries depend on the eigenvector normalisation (:data:`NORMALISATION`), which
    the paper does not state; what holds in any normalisation is that both vanish at
    U*_ref and that Eq. (aexp) has no inter-mode entry at any order (``expand_inter``).
    ``retained_by_order`` repeats the retained-block error for each order K.
    """
    red = reduction(harvester, basis=basis, u_ref=u_ref)
    q = red.basis.q
    diagonal = np.zeros((q, q), dtype=bool)
    for mode in red.basis.modes:
        diagonal[mode.columns, mode.columns] = True
    rows = []
    paper = _paper_rows("tab:coupling")
    for u in (float(u) for u in speeds):
        reproj = reduced_jacobian(u, harvester, basis=basis, u_ref=u_ref, treatment="reproject")
        by_order, inter_of_expand = {}, 0.0
        for k in sorted(set(orders) | {order}):
            expand = reduced_jacobian(u, harvester, basis=basis, u_ref=u_ref, treatment="expand",
                                      order=k)
            inter_of_expand = max(inter_of_expand, float(np.max(np.abs(expand[~diagonal]))))
            err = np.abs(expand - reproj)
            by_order[k] = (float(err[diagonal].max()), float(err[~diagonal].max()))
        retained, inter = by_order[order]
        rows.append({"u_star": u, "retained": retained, "inter": inter,
                     "ratio": inter / retained if retained > 1e-12 else None,
                     "expand_inter": inter_of_expand,
                     "retained_by_order": {str(k): v[0] for k, v in by_order.items()},
                     "paper": {k: v for k, v in paper.get(u, {}).items() if k != "u_star"}})
    ratios = [r["ratio"] for r in rows if r["ratio"] is not None]
    return {"order": order, "normalisation": NORMALISATION, "rows": rows,
            "median_ratio": float(np.median(ratios)) if ratios else None}


def projection_analysis(*, u_star: float = U_REF, harvester: Harvester = CASE,
                        u_ref: float = U_REF, basis: str = BASIS, **options) -> dict:
    """Section 5.4: why the four-state NROM loses voltage.

    Projects the converged NFOM cycle onto the subspace, x -> V W^T x, and measures it
    as the NFOM is measured; the electrical modes' share of the voltage on the NFOM
    cycle; the circuit gain |s|/|s + lambda| (lambda = 1/(U* r)) of Eq. (circuit) at the
    critical eigenvalue and at the limit-cycle frequency, beside the voltage-to-plunge
    ratios the critical eigenvector and the NFOM cycle carry.
    """
    from ..march.measure import measure_cycle

    if not harvester.enabled:
        raise ValueError("the voltage analysis needs a harvester")
    fom_sys = nfom(u_star, harvester=harvester)
    rom_sys = nrom(u_star, harvester, basis=basis, u_ref=u_ref, treatment="reproject")
    fom, rom = march_all([fom_sys, rom_sys], keep_history=True, **options)
    if not (_has_cycle(fom) and _has_cycle(rom)):
        raise ValueError(f"no limit cycle at U* = {u_star:g} to analyse")
    t, x = fom.history["t"], fom.history["x"]
    case = dict(chi=harvester.chi, r=harvester.r, mounting=harvester.mounting)
    full_m = measure_cycle(t, x, **case)
    Vb, Wb = rom_sys.basis, rom_sys.projector.T
    proj_m = measure_cycle(t, x @ (Vb @ Wb.T).T, **case)
    el = reduction(harvester, basis="critical,electrical", u_ref=u_ref).basis
    cols = [c for m in el.modes if m.type != "critical" for c in range(m.columns.start, m.columns.stop)]
    electrical_v = float(np.max(np.abs(x @ el.W[:, cols] @ el.V[V_ROW, cols])))
    pole = 1.0 / (u_star * harvester.r)
    crit = reduction(harvester, basis=basis, u_ref=u_ref).basis.modes[0]
    phi = rom_sys.basis[:, crit.columns.start] - 1j * rom_sys.basis[:, crit.columns.start + 1]
    omega0 = fom.omega
    gain_crit = abs(crit.eigenvalue) / abs(crit.eigenvalue + pole)
    gain_lco = omega0 / abs(1j * omega0 + pole)
    projected = relative_errors(proj_m, full_m)
    return {
        "u_star": u_star,
        "projected_errors": {k: projected[k] for k in ("alpha", "xi", "delta", "v")},
        "v_nfom": fom.v, "v_projected": proj_m["v"], "v_nrom": rom.v,
        "nrom_further_v_loss_pct": 100.0 * (proj_m["v"] - rom.v) / proj_m["v"],
        "electrical_v": electrical_v,
        "circuit_lambda": pole,
        "critical_eigenvalue": [crit.eigenvalue.real, crit.eigenvalue.imag],
        "circuit_gain_critical": gain_crit,
        "eigenvector_v_over_xi": float(abs(phi[V_ROW]) / abs(phi[XI])),
        "omega0": omega0, "circuit_gain_lco": gain_lco,
        "nfom_v_over_xi": fom.v / fom.xi,
        "predicted_v_shortfall_pct": 100.0 * (1.0 - gain_crit / gain_lco),
    }
