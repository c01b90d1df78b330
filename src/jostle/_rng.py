"""Randomness as an argument: normalising ``rng`` values and spawning children.

Nothing in jostle calls the global generators of :mod:`numpy.random` or :mod:`random`.
"""

from __future__ import annotations

from typing import TypeAlias

import numpy as np

from jostle.errors import ParameterError

__all__ = ["RNGLike", "as_generator", "as_seed_sequence", "entropy_of", "root_and_entropy",
           "spawn"]

RNGLike: TypeAlias = np.random.Generator | np.random.SeedSequence | int | None


def as_seed_sequence(rng: RNGLike) -> np.random.SeedSequence:
    """Return a SeedSequence for ``rng`` (int, SeedSequence, Generator or None)."""
    if isinstance(rng, np.random.SeedSequence):
        return rng
    if isinstance(rng, np.random.Generator):
        seed_seq = rng.bit_generator.seed_seq
        if isinstance(seed_seq, np.random.SeedSequence):
            # Spawning advances the generator's SeedSequence child counter, so repeated calls
            # with the same generator give fresh, reproducible streams.
            return seed_seq.spawn(1)[0]
        return np.random.SeedSequence(int(rng.integers(0, 2**63 - 1)))
    if rng is None:
        return np.random.SeedSequence()
    if isinstance(rng, bool) or not isinstance(rng, int | np.integer):
        raise ParameterError(f"rng={rng!r}: expected an int seed, a SeedSequence, a Generator or None")
    if int(rng) < 0:
        raise ParameterError(f"rng={rng!r}: a seed must be a non-negative integer")
    return np.random.SeedSequence(int(rng))


def as_generator(rng: RNGLike) -> np.random.Generator:
    """Return a Generator for ``rng``; a Generator passes through unchanged."""
    if isinstance(rng, np.random.Generator):
        return rng
    return np.random.default_rng(as_seed_sequence(rng))


def spawn(rng: RNGLike, n: int) -> list[np.random.SeedSequence]:
    """Return ``n`` independent child SeedSequences of ``rng`` (never ``seed + i``)."""
    if n < 0:
        raise ParameterError(f"n={n}: expected a non-negative number of children")
    return as_seed_sequence(rng).spawn(n)


def entropy_of(rng: RNGLike) -> int | None:
    """The root entropy of ``rng`` when it can be recovered (for recording in results)."""
    if isinstance(rng, int | np.integer) and not isinstance(rng, bool):
        return int(rng)
    if isinstance(rng, np.random.SeedSequence):
        ent = rng.entropy
        return int(ent) if isinstance(ent, int) else None
    return None


def root_and_entropy(rng: RNGLike) -> tuple[np.random.SeedSequence, int | None]:
    """The root SeedSequence of a run and the entropy recorded for it.

    The entropy is :func:`entropy_of` ``rng`` (None for a Generator), else the root's own integer
    entropy (a fresh ``None`` seed, or a Generator's spawned child, records what it drew).
    """
    root = as_seed_sequence(rng)
    entropy = entropy_of(rng) if not isinstance(rng, np.random.Generator) else None
    if entropy is None and isinstance(root.entropy, int):
        entropy = int(root.entropy)
    return root, entropy
