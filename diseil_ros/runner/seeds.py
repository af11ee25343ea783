"""The run seed's independent streams (shared by the in-process loop and the coordinator)."""
from __future__ import annotations

from typing import Any

import numpy as np


class SeedStreams:
    """Independent, reproducible streams per purpose, derived from the run seed."""

    POLICY_STREAM = 7

    def __init__(self, seed: int) -> None:
        d0, resets, method = np.random.SeedSequence(seed).spawn(3)
        self.seed = seed
        self.d0 = np.random.default_rng(d0)
        self.resets = np.random.default_rng(resets)
        self.method = np.random.default_rng(method)

    def policy_seed(self, fit_index: int) -> int:
        """The torch seed of the fit after ``fit_index`` demonstrations."""
        sequence = np.random.SeedSequence([self.seed, self.POLICY_STREAM, fit_index])
        return int(sequence.generate_state(1)[0] % (2**31))

    def state(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """The bit-generator states of the streams a round draws from (resets, method); the
        D0 stream is spent in round 0 and the policy seeds are derived, not drawn."""
        return dict(self.resets.bit_generator.state), dict(self.method.bit_generator.state)

    def restore(self, resets: dict[str, Any], method: dict[str, Any]) -> None:
        self.resets.bit_generator.state = resets
        self.method.bit_generator.state = method
