"""NROM against NFOM: tab:romfom, tab:basis, the ROM columns of
tab:linear, tab:coupling and the Section 5.4 analysis, against the paper's printed values."""
import json
import subprocess
import sys

import pytest

from harvester_sim.paper_values import Printed, load, printed
from harvester_sim.studies import romfom as study

ROMFOM_KEYS = ("alpha", "xi", "delta", "v", "mean_power")


@pytest.fixture(scope="module")
def romfom():
    return study.romfom_table()


@pytest.fixture(scope="module")
def basis_table():
    return study.basis_table()


@pytest.fixture(scope="module")
def linear():
    return study.linear_table()


def rows_at(table, u, treatment):
    return next(r for r in table["rows"] if r["u_star"] == u and r["treatment"] == treatment)


def test_tab_romfom_all_eighty_entries(romfom):
    checked, wrong = 0, []
    for prow in load()["tab:romfom"]["rows"]:
        u = float(prow["u_star"])
        for treatment in ("expand", "reproject"):
            if treatment not in prow:
                continue
            row = rows_at(romfom, u, treatment)
            assert Printed(prow["alpha_nfom_deg"]).agrees(row["alpha_nfom_deg"])
            for key in ROMFOM_KEYS:
                checked += 1
                if not Printed(prow[treatment][key]).agrees(row["errors"][key]):
                    wrong.append((u, treatment, key, row["errors"][key], prow[treatment][key]))
    assert checked == 80 and not wrong


def test_below_the_hopf_point(romfom):
    for treatment in ("expand", "reproject"):
        row = rows_at(romfom, 6.2, treatment)
        assert row["nfom_status"] == "decayed" and row["status"] == "decayed"
    # U* = 6.30: the NFOM and Eq. (areproj) decay, Eq. (aexp) settles on a spurious cycle
    assert rows_at(romfom, 6.3, "reproject")["status"] == "decayed"
    spurious = rows_at(romfom, 6.3, "expand")
    assert spurious["nfom_status"] == "decayed"
    assert spurious["status"] == "converged" and spurious["alpha_deg"] > 0.1
    assert all(v is None for v in spurious["errors"].values())


def test_period_two_under_the_expansion_at_8(romfom):
    row = rows_at(romfom, 8.0, "expand")
    assert row["status"] == "period-two"
    assert printed("text", "expand_period_u800").agrees(row["period"])
    assert all(rows_at(romfom, u, "reproject")["status"] == "converged" for u in study.ROMFOM_SPEEDS[2:])


def test_period_shortfalls(romfom):
    def shortfall(treatment, exclude=()):
        errors = [-r["errors"]["period"] for r in romfom["rows"]
                  if r["treatment"] == treatment and r["errors"]["period"] is not None
                  and r["u_star"] not in exclude]
        return min(errors), max(errors)
    lo, hi = shortfall("reproject")
    assert printed("text", "reproject_period_shortfall_min_pct").agrees(lo)
    assert printed("text", "reproject_period_shortfall_max_pct").agrees(hi)
    lo, hi = shortfall("expand", exclude=(8.0,))
    assert printed("text", "expand_period_shortfall_min_pct").agrees(lo)
    assert printed("text", "expand_period_shortfall_max_pct").agrees(hi)
    assert rows_at(romfom, 8.0, "expand")["errors"]["period"] > 0


def test_section_5_4_prose_on_the_sweep(romfom, basis_table):
    def err(u, treatment, key):
        return rows_at(romfom, u, treatment)["errors"][key]
    cycles = [u for u in study.ROMFOM_SPEEDS if err(u, "expand", "alpha") is not None]
    expand = {u: err(u, "expand", "alpha") for u in cycles}
    top, bottom = max(expand, key=expand.get), min(expand, key=expand.get)
    assert printed("text", "expand_pitch_error_max_pct").agrees(expand[top])
    assert printed("text", "expand_pitch_error_max_u_star").agrees(top)
    assert printed("text", "expand_pitch_error_min_pct").agrees(expand[bottom])
    assert printed("text", "expand_pitch_error_min_u_star").agrees(bottom)
    reproject = [err(u, "reproject", "alpha") for u in cycles]
    assert printed("text", "reproject_pitch_error_min_pct").agrees(min(reproject))
    assert printed("text", "reproject_pitch_error_max_pct").agrees(max(reproject))
    assert printed("text", "reproject_flap_error_u640_pct").agrees(err(6.4, "reproject", "delta"))
    assert printed("text", "reproject_flap_error_u800_pct").agrees(err(8.0, "reproject", "delta"))
    assert printed("text", "rom_uref_pitch_error_pct").agrees(err(7.0, "reproject", "alpha"))
    assert printed("text", "rom_uref_plunge_error_pct").agrees(err(7.0, "reproject", "xi"))
    assert printed("text", "rom_uref_voltage_shortfall_pct").agrees(-err(7.0, "reproject", "v"))
    assert printed("text", "rom_uref_flap_shortfall_pct").agrees(-err(7.0, "reproject", "delta"))
    assert printed("text", "rom_uref_period_shortfall_pct").agrees(-err(7.0, "reproject", "period"))
    by_basis = {r["basis"]: r["errors"] for r in basis_table["rows"]}
    assert printed("text", "critical_only_pitch_error_pct").agrees(by_basis["critical"]["alpha"])
    assert printed("text", "critical_only_plunge_error_pct").agrees(by_basis["critical"]["xi"])
    assert printed("text", "electrical_modes_voltage_error_pct").agrees(
        by_basis["critical,second,electrical"]["v"])
    assert printed("text", "eight_state_voltage_error_pct").agrees(
        by_basis["critical,second,flap,electrical"]["v"])


def test_tab_basis_all_entries(basis_table):
    wrong, checked = [], 0
    for prow in load()["tab:basis"]["rows"]:
        row = next(r for r in basis_table["rows"] if r["basis"] == prow["basis"])
        assert row["status"] == "converged"
        for key, text in prow["errors"].items():
            checked += 1
            if not Printed(text).agrees(row["errors"][key]):
                wrong.append((prow["basis"], key, row["errors"][key], text))
    assert checked == 32 and not wrong


def test_tab_linear_rom_columns(linear):
    paper = load()["tab:linear"]
    checked = 0
    for prow, row in zip(paper["rows"], linear["rows"]):
        assert Printed(prow["u_star"]).agrees(row["u_star"])
        for key in ("fom", "expand", "reproject"):
            assert Printed(prow[key]).agrees(row[key]), (row["u_star"], key, row[key], prow[key])
            checked += key != "fom"
    assert checked == 24
    for key in ("expand", "reproject"):
        assert Printed(paper["max_abs_deviation"][key]).agrees(linear["max_abs_deviation"][key])
    for key in ("fom", "expand", "reproject"):
        assert printed("text", f"hopf_{key}").agrees(linear["hopf"][key])
    fom_hopf = linear["hopf"]["fom"]
    for key in ("expand", "reproject"):
        assert printed("text", f"hopf_{key}_error_pct").agrees(100 * (linear["hopf"][key] / fom_hopf - 1))


def test_expansion_order_at_8_5(linear):
    study_ = linear["order_study"]
    assert study_["u_star"] == 8.5
    assert printed("text", "growth_fom_u850").agrees(study_["fom"])
    k2, k3 = study_["expand"]["2"], study_["expand"]["3"]
    assert printed("text", "growth_expand_k2_u850").agrees(k2)
    assert printed("text", "growth_expand_k3_u850").agrees(k3)
    assert printed("text", "growth_expand_k3_overshoot_u850").agrees(k3 - study_["fom"])
    assert printed("text", "growth_expand_k2_undershoot_u850").agrees(study_["fom"] - k2)


def test_section_5_4_voltage_analysis():
    out = study.projection_analysis()
    e = out["projected_errors"]
    assert printed("text", "projected_nfom_pitch_error_pct").agrees(abs(e["alpha"]))
    assert printed("text", "projected_nfom_plunge_error_pct").agrees(abs(e["xi"]))
    assert printed("text", "projected_nfom_voltage_loss_pct").agrees(-e["v"])
    assert printed("text", "projected_nfom_voltage_in_subspace").agrees(out["v_projected"])
    assert printed("text", "nrom_voltage_in_subspace").agrees(out["v_nrom"])
    assert printed("text", "reduced_dynamics_further_voltage_loss_pct").agrees(out["nrom_further_v_loss_pct"])
    assert printed("text", "electrical_modes_voltage_share").agrees(out["electrical_v"])
    assert printed("text", "circuit_lambda").agrees(out["circuit_lambda"])
    assert printed("text", "critical_pair_s_re").agrees(out["critical_eigenvalue"][0])
    assert printed("text", "critical_pair_s_im").agrees(out["critical_eigenvalue"][1])
    assert printed("text", "circuit_gain_critical_pair").agrees(out["circuit_gain_critical"])
    # "the eigenvector carries exactly that ratio": Eq. (circuit) on an eigenvector
    assert out["eigenvector_v_over_xi"] == pytest.approx(out["circuit_gain_critical"], rel=1e-12)
    assert printed("text", "lco_omega0").agrees(out["omega0"])
    assert printed("text", "circuit_gain_lco").agrees(out["circuit_gain_lco"])
    assert printed("text", "nfom_voltage_plunge_ratio").agrees(out["nfom_v_over_xi"])
    assert printed("text", "predicted_voltage_shortfall_pct").agrees(out["predicted_v_shortfall_pct"])


def test_tab_coupling_invariants():
    table = study.coupling_table()
    paper = load()["tab:coupling"]["rows"]
    assert [r["u_star"] for r in table["rows"]] == [float(p["u_star"]) for p in paper]
    for row, prow in zip(table["rows"], paper):
        # Eq. (aexp) has no inter-mode entry at any velocity and any order
        assert row["expand_inter"] == 0.0
        if row["u_star"] == 7.0:
            # one matrix up to rounding (entries 0.07; measured 1.9e-16 and 2.5e-16)
            assert row["retained"] < 1e-15 and row["inter"] < 1e-15 and row["ratio"] is None
        else:
            # the entries depend on the eigenvector normalisation, which the paper does not
            # state; with LAPACK's (study.NORMALISATION) the retained-mode entries are
            # 2.8-3.9 % below the paper's and the inter-mode ones 2.3-2.7 % above
            assert row["retained"] == pytest.approx(float(prow["retained"]), rel=0.045)
            assert row["inter"] == pytest.approx(float(prow["inter"]), rel=0.03)
    # so the ratio, "about twice" (median 1.9 printed), comes out 8.3 % higher: 2.06
    assert table["median_ratio"] == pytest.approx(float(printed("text", "coupling_ratio_median")),
                                                  rel=0.09)
    top = table["rows"][-1]
    assert top["u_star"] == 8.5 and top["inter"] == max(r["inter"] for r in table["rows"])


def test_cli_json_contracts():
    def run(*args):
        out = subprocess.run([sys.executable, "-m", "harvester_sim.cli.main", *args, "--json"],
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout)

    rom = run("rom-table", "--u-star", "6.3", "7.0")
    assert len(rom["rows"]) == 4
    row = rom["rows"][0]
    assert {"u_star", "treatment", "status", "alpha_nfom_deg", "errors"} <= set(row)
    assert set(row["errors"]) == {"alpha", "xi", "delta", "v", "mean_power", "period"}
    basis = run("basis-table", "--basis", "critical", "critical,second")
    assert [(r["basis"], r["q"]) for r in basis["rows"]] == [("critical", 2), ("critical,second", 4)]
    assert {"alpha", "xi", "delta", "v"} <= set(basis["rows"][0]["errors"])
    lin = run("rom-linear", "--u-star", "7.0", "8.5")
    assert set(lin["rows"][0]) >= {"u_star", "fom", "expand", "reproject"}
    assert set(lin["hopf"]) == {"fom", "expand", "reproject"}
    coupling = run("coupling-table", "--u-star", "7.5")
    assert {"u_star", "retained", "inter", "ratio"} <= set(coupling["rows"][0])
    bad = subprocess.run([sys.executable, "-m", "harvester_sim.cli.main", "rom-table", "--basis", "pitch"],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr and len(bad.stderr.splitlines()) == 1
