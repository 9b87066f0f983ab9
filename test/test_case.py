"""The typed case of a system: what nfom() and nrom() record, its validation, and the
consumers that need it refusing a system without one instead of guessing."""
from __future__ import annotations

import numpy as np
import pytest

from harvester_sim.march import find_lco
from harvester_sim.model import BASELINE, Case, Harvester, PolynomialSystem, nfom
from harvester_sim.model.system import CASE_KEYS
from harvester_sim.reduction import nrom


def test_nfom_and_nrom_record_their_case():
    fom = nfom(7.25, harvester=Harvester("pitch", 0.5, 10.0))
    assert fom.case == Case("nfom", 7.25, "pitch", 0.5, 10.0)
    assert fom.case.harvester == Harvester("pitch", 0.5, 10.0)
    assert fom.case.power_factor == pytest.approx(0.05)
    rom = nrom(7.5, Harvester(), basis="critical,second", u_ref=7.0, treatment="expand")
    assert rom.case.as_dict() == {"model": "nrom", "u_star": 7.5, "mounting": "plunge",
                                  "chi": 0.2, "r": 1.0, "treatment": "expand",
                                  "basis": "critical,second", "u_ref": 7.0, "q": 4,
                                  "order": 3, "u_cubic": 7.0}
    assert set(rom.case.as_dict(CASE_KEYS)) == set(CASE_KEYS)
    assert nfom(7.0, harvester=BASELINE).case.power_factor is None


def test_info_is_a_read_only_view_of_the_case():
    system = nfom(7.0)
    assert dict(system.info) == system.case.as_dict()
    with pytest.raises(TypeError):
        system.info["mounting"] = "pitch"
    bare = PolynomialSystem(a=[[0.0, 1.0], [-1.0, 0.0]], g=[[0.0], [1.0]], p=[[0.0, 1.0]],
                            coeffs=[[-1.0, 0.0]])
    assert bare.case is None and dict(bare.info) == {}


@pytest.mark.parametrize("kwargs, word", [
    ({"model": "both"}, "model"), ({"mounting": "wing"}, "mounting"), ({"chi": -1.0}, "chi"),
    ({"r": 0.0}, "r"), ({"u_star": float("nan")}, "u_star"), ({"treatment": "taylor"}, "treatment"),
    ({"u_ref": 0.0}, "u_ref"),
])
def test_a_bad_case_is_refused(kwargs, word):
    with pytest.raises(ValueError, match=word):
        Case(**{"model": "nfom", "u_star": 7.0, "mounting": "plunge", "chi": 0.2, "r": 1.0,
                **kwargs})


def test_a_system_needs_a_case_to_be_measured():
    """The march measures the voltage and the power from the case: a full-size system
    without one is refused, not measured with a guessed mounting."""
    fom = nfom(7.0)
    bare = PolynomialSystem(a=fom.a, g=fom.g, p=fom.p, coeffs=fom.coeffs, b=fom.b)
    with pytest.raises(ValueError, match="case"):
        find_lco(bare, block_steps=2000, max_blocks=3)
    with pytest.raises(ValueError, match="must be a Case"):
        PolynomialSystem(a=np.eye(2), g=np.zeros((2, 1)), p=np.zeros((1, 2)),
                         coeffs=[[0.0, 0.0]], case={"mounting": "plunge"})
