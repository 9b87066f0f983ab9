"""``--wing FILE`` on the sizing commands: SI keys beside every existing key, checked
against tab:flutter, the paper's common reference and V^2/R; bad files refused in one
line with exit status 2."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from _cli import as_command, in_process
from harvester_sim.model.wing import to_si
from test_wing import worked_example

ROOT = Path(__file__).resolve().parent.parent
WING = ROOT / "config" / "wind_tunnel_wing.yaml"


def run_json(capsys, *argv) -> dict:
    code, out, err = in_process(capsys, *argv, "--json")
    assert code == 0, err
    return json.loads(out)


def test_flutter_in_m_s_is_tab_flutter_times_b_omega_alpha(capsys):
    plain = run_json(capsys, "flutter")
    si = run_json(capsys, "flutter", "--wing", WING)
    assert {k: si[k] for k in plain} == plain                  # every existing key, unchanged
    # tab:flutter, plunge, chi = 0.2, r = 1: U*_F = 6.306942 (doc/model.md, MODEL.md 5.3)
    assert si["flutter_speed_m_s"] == pytest.approx(6.306942 * 0.1 * 25.0, rel=1e-6)
    assert si["flutter_frequency_hz"] == pytest.approx(
        si["omega_flutter"] * si["u_star_flutter"] * 25.0 / (2 * math.pi), rel=1e-12)
    assert si["load_resistance_ohm"] == pytest.approx(1.0 / (25.0 * 1e-7), rel=1e-12)
    assert si["wing"]["semichord_m"] == 0.1 and si["wing"]["span_m"] == 0.5
    code, out, _ = in_process(capsys, "flutter", "--wing", WING)
    assert code == 0 and "U_F = 15.767 m/s" in out and "400 kohm" in out


def test_lco_power_in_watts_by_two_routes(capsys):
    """mean_power_w (from <p> and the plunge stiffness) against the common-reference power
    times s m b^2 omega_alpha^3 (paper Section 2.2), and the text in mm, V, mW."""
    case = run_json(capsys, "lco", "--u-star", "7", "--wing", WING)
    wing = worked_example()
    reference = wing.span * wing.mass * wing.semichord**2 * wing.omega_alpha**3
    assert case["status"] == "converged"
    assert case["mean_power_w"] == pytest.approx(case["mean_power_ref"] * reference, rel=1e-12)
    assert case["mean_power_w"] == pytest.approx(5.41e-3, rel=1e-3)        # the file's comment
    assert case["plunge_m"] == pytest.approx(0.1 * case["xi"], rel=1e-15)
    assert case["flow_speed_m_s"] == pytest.approx(17.5, rel=1e-15)
    assert case["period_s"] == pytest.approx(case["period"] / (7.0 * 25.0), rel=1e-12)
    assert case["voltage_v"] == pytest.approx(65.7, rel=1e-3)


def test_gust_peak_power_is_peak_voltage_squared_over_r(capsys):
    """The step response's peak power (chi v^2/r at the peak |v|) in W against V^2/R with
    V and R from their own keys; the energy in J against E = K_h b^2/U* int p dtau."""
    out = run_json(capsys, "gust-response", "--wing", WING)
    peak, hist = out["summary"]["history"]["peak"], out["summary"]["history"]
    assert peak["power_w"] == pytest.approx(peak["voltage_v"]**2 / out["load_resistance_ohm"],
                                            rel=1e-9)
    wing = worked_example()
    assert hist["energy_j"] == pytest.approx(
        hist["energy"] * wing.stiffness() * wing.semichord**2 / 6.0, rel=1e-12)
    assert out["gust"]["amplitude_m_s"] == pytest.approx(0.01 * 6.0 * 2.5, rel=1e-12)
    assert out["case"]["flow_speed_m_s"] == pytest.approx(15.0, rel=1e-15)


def test_power_map_cells_and_optimum_agree_in_watts(capsys):
    out = run_json(capsys, "power-map", "--chi", "0.2", "--r", "1", "1.778", "--workers", "1",
                   "--block-steps", "20000", "--wing", WING)
    best = max(out["cells"], key=lambda c: c["mean_power_ref"] or -1.0)
    assert out["optimum"]["mean_power_w"] == pytest.approx(best["mean_power_w"], rel=1e-12)
    for cell in out["cells"]:
        assert cell["load_resistance_ohm"] == pytest.approx(cell["r"] * 4e5, rel=1e-12)
        assert cell["mean_power_w"] == pytest.approx(
            float(to_si(worked_example(), "power", cell["mean_power"])), rel=1e-12)


@pytest.mark.parametrize("text, word", [
    (None, "cannot read"),
    ("/**: [1\n", "not valid YAML"),
    ("- 1\n", "expected one node entry"),
    ("/**:\n  ros__parameters:\n    semichrd: 0.1\n    semichord: 0.1\n    capacitance: 1.0e-7\n"
     "    air_density: 1.2\n", "unknown parameter semichrd"),
    ("/**:\n  ros__parameters:\n    semichord: -0.1\n    capacitance: 1.0e-7\n"
     "    air_density: 1.2\n", "semichord must be > 0"),
    ("/**:\n  ros__parameters:\n    semichord: 0.1\n    capacitance: 1e-7\n"
     "    air_density: 1.2\n", "capacitance must be a number"),
    ("/**:\n  ros__parameters:\n    semichord: 0.1\n    air_density: 1.2\n", "missing capacitance"),
])
def test_bad_wing_files_are_refused_in_one_line(tmp_path, text, word):
    path = tmp_path / "wing.yaml"
    if text is not None:
        path.write_text(text)
    result = as_command("flutter", "--wing", path)
    assert result.returncode == 2
    assert word in result.stderr and result.stderr.count("\n") == 1, result.stderr
    assert "Traceback" not in result.stderr


def test_lco_in_turbulence_carries_si_keys(capsys):
    out = run_json(capsys, "lco", "--gust", "dryden", "--duration", "500", "--settle", "200",
                   "--wing", WING)
    wing = worked_example()
    for regime in ("turbulent", "calm"):
        assert out[regime]["mean_power_w"] == pytest.approx(
            float(to_si(wing, "power", out[regime]["mean_power"])), rel=1e-12)
        assert out[regime]["voltage_rms_v"] == pytest.approx(
            float(to_si(wing, "voltage", out[regime]["v_rms"])), rel=1e-12)
    assert out["flow_speed_m_s"] == pytest.approx(17.5, rel=1e-15)


def test_the_case_is_the_command_lines_and_a_differing_file_case_is_noted(capsys):
    code, out, err = in_process(capsys, "flutter", "--mounting", "pitch", "--chi", "0.5",
                                "--r", "14.7", "--wing", WING, "--json")
    si = json.loads(out)
    # tab:flutter text: pitch, chi = 0.5, r = 14.7 gives U*_F = 8.0058 (MODEL.md 8.005752)
    assert code == 0 and si["flutter_speed_m_s"] == pytest.approx(8.005752 * 2.5, rel=1e-6)
    assert si["load_resistance_ohm"] == pytest.approx(14.7 * 4e5, rel=1e-12)
    assert err.count("\n") == 1 and "mounting 'plunge' in the file, 'pitch' here" in err
    code, out, _ = in_process(capsys, "flutter", "--mounting", "none", "--wing", WING, "--json")
    assert code == 0 and "load_resistance_ohm" not in json.loads(out)
