"""Independent random streams for the runs of an experiment.

A run's seed ``s`` is the entropy of a :class:`numpy.random.SeedSequence`; each purpose
(the training environments, the evaluation environment) is one of its spawned children,
and each environment a child of that: ``SeedSequence(s).spawn(...)``, in a fixed order
(:data:`STREAMS`). An environment's reset seed is 128 bits of its child's state, so the
streams of two runs (or two environments, or two purposes) are independent: no
environment of run ``s`` sees the contexts or the noise of an environment of run ``s + 1``,
as it did with the convention ``seed + i`` (environment 1 of run 0 was environment 0 of
run 1). Gymnasium's ``reset(seed=...)`` takes an integer of any size and hashes it with
``SeedSequence`` itself.
"""

from __future__ import annotations

import numpy as np

from gear_env.support.validation import InputError, integer

__all__ = ["STREAMS", "stream_seeds"]

#: The purposes of a run's streams, as the spawn index of its seed's SeedSequence.
STREAMS = {"train": 0, "evaluation": 1}


def stream_seeds(seed: int, purpose: str, n: int) -> list[int]:
    """The reset seeds of ``n`` environments for ``purpose`` of the run seeded ``seed``.

    Parameters
    ----------
    seed : int
        The run's seed, >= 0.
    purpose : {"train", "evaluation"}
        Which of the run's streams (:data:`STREAMS`).
    n : int
        Environments, >= 1.

    Returns
    -------
    list of int
        Non-negative integers below 2**128, one per environment: the children of
        ``SeedSequence(seed).spawn(len(STREAMS))[STREAMS[purpose]]``, 128 bits of each.

    Examples
    --------
    >>> a = stream_seeds(0, "train", 2)
    >>> b = stream_seeds(1, "train", 2)
    >>> len(set(a + b))
    4
    """
    seed = integer("seed", seed, low=0)
    n = integer("n", n, low=1)
    if purpose not in STREAMS:
        raise InputError(f"purpose must be one of {', '.join(STREAMS)}, got {purpose!r}")
    root = np.random.SeedSequence(seed).spawn(len(STREAMS))[STREAMS[purpose]]
    return [
        int.from_bytes(child.generate_state(4, np.uint32).tobytes(), "little")
        for child in root.spawn(n)
    ]
