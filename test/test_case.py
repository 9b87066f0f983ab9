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


def test_a_log_that_does_not_record_its_case_is_refused(tmp_path, capsys):
    """compare and snapshot read the case from the log's own configuration: without the
    mounting and chi they say so (exit 2), instead of measuring a default harvester."""
    from _runlog import write_run_log
    from harvester_sim.cli.main import main
    from harvester_sim.logs import McapLogger, read_log

    both = tmp_path / "both.mcap"
    write_run_log(both, [(7.0, 400)], record_every=10, omega_alpha=10.0, extra_topics=False)
    log = read_log(both)
    bare = tmp_path / "bare.mcap"
    config = {k: v for k, v in log.config.items() if k not in ("mounting", "chi")}
    with McapLogger(bare, config) as out:
        for topic in log.topic_channels():
            out.add_channel(topic, log.type_of(topic))
        for cid, t, _, data in log.select():
            out.write_serialized(log.channels[cid].topic, data, t)
    assert main(["compare", str(both), "--json"]) == 0
    capsys.readouterr()
    for argv in (["compare", str(bare), "--json"],
                 ["snapshot", str(bare), "--at", "0.1", "--out", str(tmp_path / "s.png")]):
        assert main(argv) == 2
        out, err = capsys.readouterr()
        assert out == "" and "records no mounting, chi" in err, err
