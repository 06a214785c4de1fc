"""Per-link random streams and the frame-loss processes (Bernoulli, Gilbert-Elliott)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from auvform.comms.params import LossParams
from auvform.messages import DropReason

# Separate streams per purpose, so that changing the jitter does not change which frames are lost.
PURPOSE_LOSS = 0
PURPOSE_JITTER = 1
PURPOSE_FADING = 2       # physical channels: the per-frame fading gain
PURPOSE_BIT_ERRORS = 3   # physical channels: the uniform draw judged against the frame's survival


def link_rng(seed: int, sender: int, receiver: int, purpose: int) -> np.random.Generator:
    """The random stream of one link (sender -> receiver) for one purpose.

    Seeded from the mission seed and the two addresses only, so a link's draws do not depend on how
    many other vehicles exist or in which order their frames arrive.
    """
    return np.random.default_rng(np.random.SeedSequence([seed, sender, receiver, purpose]))


class LinkLoss:
    """The loss process of one link: `draw()` once per frame heard on the link, in send order
    (DropReason.NONE if the frame survives, else LOSS for Bernoulli or BURST for Gilbert-Elliott).

    The Gilbert-Elliott chain starts in a state drawn from its stationary distribution (so that short
    runs are not biased towards the good state); each frame is judged in the current state, then the
    chain makes its transition.
    """

    __slots__ = ("_bad", "_params", "_rng", "draw")

    def __init__(self, params: LossParams, rng: np.random.Generator) -> None:
        self._params = params
        self._rng = rng
        self._bad = params.model == "gilbert_elliott" and rng.random() < params.stationary_bad
        # `draw` is bound once to the model's own function: it is called for every frame heard.
        self.draw: Callable[[], int]
        if params.model == "bernoulli":
            self.draw = self._bernoulli
        elif params.model == "gilbert_elliott":
            self.draw = self._gilbert_elliott
        else:
            self.draw = _no_loss

    def _bernoulli(self) -> int:
        """DropReason.LOSS with probability p, else NONE."""
        return DropReason.LOSS if self._rng.random() < self._params.p else DropReason.NONE

    def _gilbert_elliott(self) -> int:
        """Judged in the current state (BURST if lost), then the chain's transition."""
        p = self._params
        rng = self._rng
        lost = rng.random() < (p.loss_bad if self._bad else p.loss_good)
        self._bad = rng.random() >= p.p_bad_to_good if self._bad else rng.random() < p.p_good_to_bad
        return DropReason.BURST if lost else DropReason.NONE


def _no_loss() -> int:
    return DropReason.NONE
