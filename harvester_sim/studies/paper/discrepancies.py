"""Where this formulation and the paper differ, and why; the printed numbers not compared.

:data:`KNOWN_DISCREPANCIES` holds the analysis of every cell whose computed value does
not round to the printed one: the full run adds it to the cell's note, the quick set
(which CI requires to agree completely) leaves those cells out. :data:`NOT_COMPARED`
gives the reason for each number of the paper's prose that no cell computes.
"""
from __future__ import annotations

from ...model.parameters import TREATMENTS

#: (table, cell key) -> why the computed value differs from the printed one
KNOWN_DISCREPANCIES = {
    **{("text", key):
       "the maximum of U*_F(r) at chi = 0.5 is flat: the continuous maximiser is r = 13.95 with "
       "U*_F = 8.005868, which rounds to 8.0059; the paper's pair (r = 14.7, U*_F = 8.0058) is the "
       "best node of a grid of six r per decade (10^(7/6) = 14.68, U*_F = 8.005758); U*_F at "
       "r = 14.7 itself is 8.005752 (shown, not counted: an input)"
       for key in ("pitch_flutter_max", "pitch_flutter_max_r")},
    ("tab:basis", "full: q"):
        "the harvester system has 15 states, so the full spectrum gives q = 15; the paper's "
        "14 matches the state count without the transducer (its errors, 0.00, agree)",
    **{("text", f"cost_simulated_time_ratio_{t}"):
       "depends on the march driver, not the model: here NFOM and NROM stop alike once their "
       "own operator is stable and the amplitude falls (doc/model.md, NFOM march); the "
       "paper's NFOM 'stops on the spectrum' while its NROM 'waits for the transient'. "
       "Stopping the NFOM after one block at U* = 6.2 and 6.3 and marching the NROM there to "
       "the 1e-9 floor (4 and 24 blocks under Eq. (areproj); 6 blocks at 6.2 under Eq. (aexp)), "
       "all else as computed, gives 52/26 = 2.0 for Eq. (areproj) and 39/26 = 1.5 for "
       "Eq. (aexp), the paper's values"
       for t in TREATMENTS},
    **{("power map", key):
       "depends on the chi grid of the map, which the paper does not state (its r grid and the "
       "optima agree): at U* = 7 the linearly stable pitch cells per chi are 0 for chi <= 0.15, "
       "5 at 0.2, 6 at 0.25, 7 for 0.3-0.5 and 8 from 0.6 on"
       for key in ("power_map_pitch_cells_converged", "power_map_pitch_cells_linearly_stable",
                   "power_map_pitch_cells_masked")},
}

#: numbers of the paper's prose that no cell computes, with the reason
NOT_COMPARED = {
    "cost_march_length_tau": "an input of the paper's wall-clock comparison (speed is "
                             "measured by bench/)",
    "rom_uref_phase_drift_cycles": "depends on the time window of the paper's Fig. D, which "
                                   "the paper does not give",
    **{k: "wall-clock cost on the paper's machine and code; speed is measured by bench/, not "
          "reproducible to printed digits"
       for k in ("cost_apparent_speedup", "cost_speedup_min", "cost_speedup_max",
                 "cost_residual_flops", "cost_residual_arithmetic_share_pct")},
}
