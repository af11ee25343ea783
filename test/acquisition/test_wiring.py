"""The stages assembled from the run config (acquisition.wiring): the admission of new starts."""
import numpy as np

from diseil_ros.acquisition.wiring import admitted, make_prescriber, make_verifier
from diseil_ros.config import load_config
from diseil_ros.core.bridge import CoveragePrescriber
from diseil_ros.core.prescribe import Candidate, Kind, RepresentativePrescriber, Rejected
from diseil_ros.core.types import Start


def test_no_new_start_from_the_held_out_or_validation_sets(gridworld):
    cfg = load_config()
    check = admitted(cfg, gridworld)
    heldout, validation = gridworld.heldout_configs()[0], gridworld.validation_configs()[0]
    assert check(heldout)[0] == "reserved" and check(validation)[0] == "reserved"
    reordered = np.concatenate([heldout[:4], heldout[4:].reshape(-1, 2)[::-1].ravel()])
    assert check(reordered)[0] == "reserved"  # the same layout, obstacles listed otherwise
    fresh = gridworld.sample_configs(np.random.default_rng(5), 1,
                                     exclude=gridworld.reserved_layouts())[0]
    assert check(fresh) is None
    verify = make_verifier(cfg, gridworld, lambda candidate: False)
    verdict = verify(Candidate(Kind.BRIDGE, (1, 2), Start(heldout)))
    assert isinstance(verdict, Rejected) and verdict.check == "reserved"
    assert verify(Candidate(Kind.BRIDGE, (1, 2), Start(fresh))) is None


def test_the_embedded_prescriber_is_the_coverage_rule_and_a4_the_representative(gridworld):
    assert isinstance(make_prescriber(load_config(), gridworld)[0], CoveragePrescriber)
    a4 = load_config(overrides={"prescribe": {"prescriber": "representative"}})
    assert isinstance(make_prescriber(a4, gridworld)[0], RepresentativePrescriber)
