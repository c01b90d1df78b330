"""Streaming step logs into transition counts (issue 17).

A log has one row per robot step with the columns ``episode, step, state, action, next_state``
(any order, named in a header line; extra columns ignored), as CSV or JSON Lines.  With a
:class:`Discretiser`, ``state`` and ``next_state`` are replaced by continuous feature columns
``f`` and ``next_f`` for each feature ``f`` it bins.

CSV files are read in blocks of bytes and split by vectorised numpy code (separator positions,
fields gathered into fixed-width byte keys, ``np.unique`` per block); the counts of each
(state, action, next state) are ``np.unique`` counts of encoded triples, summed over blocks.
Quoted CSV fields and JSON Lines go through the standard library per line (slower).
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from jostle.errors import ModelValidationError

__all__ = ["REQUIRED_COLUMNS", "Discretiser", "TransitionCounts", "count_transitions"]

#: Columns a labelled log must have.
REQUIRED_COLUMNS = ("episode", "step", "state", "action", "next_state")

_BLOCK = 1 << 25  # 32 MiB per block
_SHIFT = 21       # bits per code in an encoded (state, action, next) triple


@dataclass(frozen=True)
class Discretiser:
    """Bins for continuous features: a state is the tuple of bin indices, labelled ``"x2|y0"``.

    Parameters
    ----------
    bins : mapping of str to sequence of float
        Increasing inner bin edges per feature; ``len(edges) + 1`` bins (``np.digitize``).

    Raises
    ------
    ModelValidationError
        On an empty mapping or edges that do not increase.

    Examples
    --------
    >>> d = Discretiser({"r": [1.0, 2.0]})
    >>> d.labels({"r": np.array([0.5, 1.5, 9.0])}).tolist()
    ['r0', 'r1', 'r2']
    """

    bins: Mapping[str, Sequence[float]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.bins:
            raise ModelValidationError("discretiser has no feature; expected at least one")
        fixed = {}
        for k, e in self.bins.items():
            arr = np.asarray(e, dtype=np.float64).ravel()
            if len(arr) > 1 and not (np.diff(arr) > 0).all():
                raise ModelValidationError(f"bin edges of feature {k!r} must increase; got {arr.tolist()}")
            fixed[str(k)] = tuple(arr.tolist())
        object.__setattr__(self, "bins", fixed)

    @property
    def features(self) -> tuple[str, ...]:
        """Feature names, in order."""
        return tuple(self.bins)

    def labels(self, values: Mapping[str, np.ndarray]) -> np.ndarray:
        """State labels of feature vectors (one array per feature)."""
        parts = []
        for f in self.features:
            idx = np.digitize(np.asarray(values[f], dtype=np.float64), self.bins[f])
            parts.append(np.char.add(f, idx.astype(str)))
        out = parts[0]
        for p in parts[1:]:
            out = np.char.add(np.char.add(out, "|"), p)
        return np.asarray(out, dtype=str)

    @classmethod
    def parse(cls, specs: Sequence[str]) -> Discretiser:
        """From CLI text ``FEATURE=e1,e2,...`` (one per feature)."""
        bins: dict[str, list[float]] = {}
        for s in specs:
            name, sep, edges = s.partition("=")
            if not sep or not name:
                raise ModelValidationError(f"--discretise {s!r}; expected FEATURE=e1,e2,...")
            try:
                bins[name.strip()] = [float(x) for x in edges.split(",") if x.strip()]
            except ValueError:
                raise ModelValidationError(f"--discretise {s!r}: bin edges must be numbers") from None
        return cls(bins)


@dataclass(frozen=True, eq=False)
class TransitionCounts:
    """Counts of (state, action, next state) from a log, and the episodes' first states.

    Attributes
    ----------
    states, actions : tuple of str
        Labels in order of first appearance in the log.
    state, action, next_state : ndarray of int64, shape (m,)
        Distinct observed triples, sorted.
    count : ndarray of int64, shape (m,)
    start_count : ndarray of int64, shape (n_states,)
        Episodes whose first step (smallest ``step``) is in each state.
    n_steps, n_episodes : int
    """

    states: tuple[str, ...]
    actions: tuple[str, ...]
    state: np.ndarray
    action: np.ndarray
    next_state: np.ndarray
    count: np.ndarray
    start_count: np.ndarray
    n_steps: int
    n_episodes: int

    @property
    def n_states(self) -> int:
        """Number of states seen."""
        return len(self.states)


class _Labels:
    """Label interning across blocks: bytes -> global code."""

    def __init__(self) -> None:
        self.index: dict[bytes, int] = {}
        self.names: list[bytes] = []

    def codes(self, uniq: Sequence[bytes], inverse: np.ndarray) -> np.ndarray:
        glob = np.empty(len(uniq), dtype=np.int64)
        for i, u in enumerate(uniq):
            k = self.index.get(u)
            if k is None:
                k = len(self.names)
                self.index[u] = k
                self.names.append(u)
            glob[i] = k
        return glob[inverse]


def _raw_keys(buf: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray | None:
    """Fields of at most 8 bytes as uint64 keys (their bytes, little-endian); None if wider."""
    length = end - start
    width = int(length.max()) if len(start) else 0
    if width > 8:
        return None
    key = np.zeros(len(start), dtype=np.uint64)
    top = len(buf) - 1
    for j in range(width):
        b = buf[np.minimum(start + j, top)].astype(np.uint64) << np.uint64(8 * j)
        key |= np.where(length > j, b, np.uint64(0))
    return key


def _field_keys(buf: np.ndarray, start: np.ndarray, end: np.ndarray) -> tuple[list[bytes], np.ndarray]:
    """Unique byte strings of fields ``buf[start:end]`` and the inverse index (vectorised)."""
    keys = _raw_keys(buf, start, end)
    if keys is not None:
        uk, inv = np.unique(keys, return_inverse=True)
        uniq = [k.tobytes().rstrip(b"\0") for k in uk.view(np.uint8).reshape(-1, 8)]
        return uniq, inv.ravel()
    width = int((end - start).max())
    offs = np.arange(width)
    pos = start[:, None] + offs[None, :]
    valid = pos < end[:, None]
    mat = np.where(valid, buf[np.minimum(pos, len(buf) - 1)], 0).astype(np.uint8)
    keys_s = np.ascontiguousarray(mat).view(f"S{width}").ravel()
    us, inv = np.unique(keys_s, return_inverse=True)
    return [bytes(u) for u in us], inv.ravel()


def _episode_ids(acc: _Acc, buf: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Episode identities as int64: the field's bytes when at most 8 (ASCII: non-negative), else
    ``-(code + 1)`` of an interned label."""
    keys = _raw_keys(buf, start, end)
    if keys is not None:
        return keys.view(np.int64)
    return -1 - acc.ep.codes(*_field_keys(buf, start, end))


def _parse_ints(buf: np.ndarray, start: np.ndarray, end: np.ndarray, what: str) -> np.ndarray:
    width = max(int((end - start).max()) if len(start) else 1, 1)
    offs = np.arange(width)
    pos = start[:, None] + offs[None, :]
    valid = pos < end[:, None]
    d = np.where(valid, buf[np.minimum(pos, len(buf) - 1)].astype(np.int64) - 48, 0)
    if ((d < 0) | (d > 9)).any() or (end <= start).any():
        raise ModelValidationError(f"column {what!r} must hold non-negative integers")
    ndig = (end - start)[:, None]
    power = np.where(valid, ndig - 1 - offs[None, :], 0)
    return (d * (10 ** power)).sum(axis=1)


class _Acc:
    """Accumulates encoded triple counts and per-episode first steps over blocks."""

    def __init__(self) -> None:
        self.st, self.ac, self.ep = _Labels(), _Labels(), _Labels()
        self.keys: list[np.ndarray] = []
        self.cnts: list[np.ndarray] = []
        self.first: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.n_steps = 0

    def add(self, ep: np.ndarray, step: np.ndarray, s: np.ndarray, a: np.ndarray,
            t: np.ndarray) -> None:
        if len(s) == 0:
            return
        if max(int(s.max()), int(t.max()), int(a.max())) >= 1 << _SHIFT:
            raise ModelValidationError(f"more than {1 << _SHIFT} distinct state or action labels")
        key = (s << (2 * _SHIFT)) | (a << _SHIFT) | t
        k, c = np.unique(key, return_counts=True)
        self.keys.append(k)
        self.cnts.append(c)
        order = np.lexsort((step, ep))
        e_sorted = ep[order]
        head = np.ones(len(order), dtype=bool)
        head[1:] = e_sorted[1:] != e_sorted[:-1]
        sel = order[head]
        self.first.append((ep[sel], step[sel], s[sel]))
        self.n_steps += len(s)

    def result(self) -> TransitionCounts:
        if self.n_steps == 0:
            raise ModelValidationError("the log has no step; expected at least one row")
        keys = np.concatenate(self.keys)
        cnts = np.concatenate(self.cnts)
        uk, inv = np.unique(keys, return_inverse=True)
        count = np.bincount(inv.ravel(), weights=cnts).astype(np.int64)
        mask = (1 << _SHIFT) - 1
        s, a, t = uk >> (2 * _SHIFT), (uk >> _SHIFT) & mask, uk & mask
        ep = np.concatenate([f[0] for f in self.first])
        stp = np.concatenate([f[1] for f in self.first])
        fs = np.concatenate([f[2] for f in self.first])
        order = np.lexsort((stp, ep))
        e_sorted = ep[order]
        head = np.ones(len(order), dtype=bool)
        head[1:] = e_sorted[1:] != e_sorted[:-1]
        n = len(self.st.names)
        start_count = np.bincount(fs[order[head]], minlength=n).astype(np.int64)
        dec = [x.decode() for x in self.st.names]
        return TransitionCounts(tuple(dec), tuple(x.decode() for x in self.ac.names), s, a, t,
                                count, start_count, self.n_steps, int(head.sum()))


def _header(line: bytes, path: Path, needed: Sequence[str]) -> dict[str, int]:
    cols = [c.strip().strip('"') for c in line.decode().rstrip("\r\n").split(",")]
    where = {c: i for i, c in enumerate(cols)}
    missing = [c for c in needed if c not in where]
    if missing:
        raise ModelValidationError(f"{path}: header lacks column(s) {', '.join(missing)}; found "
                                   f"{', '.join(cols)}")
    return where


def _blocks(fh: io.BufferedReader) -> Iterator[bytes]:
    rest = b""
    while True:
        chunk = fh.read(_BLOCK)
        if not chunk:
            if rest.strip():
                yield rest if rest.endswith(b"\n") else rest + b"\n"
            return
        chunk = rest + chunk
        cut = chunk.rfind(b"\n")
        if cut < 0:
            rest = chunk
            continue
        yield chunk[:cut + 1]
        rest = chunk[cut + 1:]


def _needed(disc: Discretiser | None) -> list[str]:
    if disc is None:
        return list(REQUIRED_COLUMNS)
    return ["episode", "step", "action", *disc.features, *(f"next_{f}" for f in disc.features)]


def _read_csv(path: Path, acc: _Acc, disc: Discretiser | None) -> None:
    with path.open("rb") as fh:
        head = fh.readline()
        where = _header(head, path, _needed(disc))
        ncol = head.count(b",") + 1
        for block in _blocks(fh):
            block = block.replace(b"\r", b"")
            if b'"' in block:
                _csv_slow(block, where, acc, disc, path)
                continue
            buf = np.frombuffer(block, dtype=np.uint8)
            nl = np.flatnonzero(buf == 10)
            # drop empty lines
            starts_line = np.concatenate([[0], nl[:-1] + 1])
            nonempty = nl > starts_line
            sep = np.flatnonzero((buf == 44) | (buf == 10))
            n_rows = int(nonempty.sum())
            if len(sep) != n_rows * ncol + int((~nonempty).sum()):
                raise ModelValidationError(f"{path}: every row needs {ncol} comma-separated fields")
            if (~nonempty).any():
                keep = np.ones(len(sep), dtype=bool)
                keep[np.searchsorted(sep, nl[~nonempty])] = False
                sep = sep[keep]
            ends = sep.reshape(n_rows, ncol)
            starts = np.empty_like(ends)
            starts[:, 1:] = ends[:, :-1] + 1
            starts[:, 0] = starts_line[nonempty]

            def col(name: str, ends: np.ndarray = ends, starts: np.ndarray = starts
                    ) -> tuple[np.ndarray, np.ndarray]:
                j = where[name]
                return starts[:, j], ends[:, j]

            ep = _episode_ids(acc, buf, *col("episode"))
            step = _parse_ints(buf, *col("step"), "step")
            a = acc.ac.codes(*_field_keys(buf, *col("action")))
            if disc is None:
                s = acc.st.codes(*_field_keys(buf, *col("state")))
                t = acc.st.codes(*_field_keys(buf, *col("next_state")))
            else:
                def floats(name: str, buf: np.ndarray = buf) -> np.ndarray:
                    u, inv = _field_keys(buf, *col(name))
                    try:
                        return np.array([float(x) for x in u])[inv]
                    except ValueError:
                        raise ModelValidationError(
                            f"{path}: feature column {name!r} must hold numbers") from None
                s = _intern(acc.st, disc.labels({f: floats(f) for f in disc.features}))
                t = _intern(acc.st, disc.labels({f: floats(f"next_{f}") for f in disc.features}))
            acc.add(ep, step, s, a, t)


def _episode_from_strings(acc: _Acc, labels: np.ndarray) -> np.ndarray:
    """The identities of :func:`_episode_ids` for labels given as strings."""
    u, inv = np.unique(labels, return_inverse=True)
    ids = np.empty(len(u), dtype=np.int64)
    for i, x in enumerate(u):
        b = str(x).encode()
        if len(b) <= 8:
            ids[i] = int(np.frombuffer(b.ljust(8, b"\0"), dtype=np.uint64)[0].view(np.int64))
        else:
            ids[i] = -1 - acc.ep.codes([b], np.zeros(1, dtype=np.int64))[0]
    return ids[inv.ravel()]


def _intern(lab: _Labels, labels: np.ndarray) -> np.ndarray:
    u, inv = np.unique(labels, return_inverse=True)
    return lab.codes([str(x).encode() for x in u], inv.ravel())


def _rows_to_acc(rows: list[dict[str, object]], acc: _Acc, disc: Discretiser | None,
                 path: Path) -> None:
    if not rows:
        return
    needed = _needed(disc)
    for k, r in enumerate(rows):
        miss = [c for c in needed if c not in r]
        if miss:
            raise ModelValidationError(f"{path}: row {k + 1} of a block lacks {', '.join(miss)}")

    def strs(name: str) -> np.ndarray:
        return np.array([str(r[name]) for r in rows])

    ep = _episode_from_strings(acc, strs("episode"))
    try:
        step = np.array([int(str(r["step"])) for r in rows], dtype=np.int64)
    except ValueError:
        raise ModelValidationError(f"{path}: column 'step' must hold integers") from None
    a = _intern(acc.ac, strs("action"))
    if disc is None:
        s = _intern(acc.st, strs("state"))
        t = _intern(acc.st, strs("next_state"))
    else:
        def fl(name: str) -> np.ndarray:
            try:
                return np.array([float(str(r[name])) for r in rows])
            except ValueError:
                raise ModelValidationError(f"{path}: feature {name!r} must hold numbers") from None
        s = _intern(acc.st, disc.labels({f: fl(f) for f in disc.features}))
        t = _intern(acc.st, disc.labels({f: fl(f"next_{f}") for f in disc.features}))
    acc.add(ep, step, s, a, t)


def _csv_slow(block: bytes, where: dict[str, int], acc: _Acc, disc: Discretiser | None,
              path: Path) -> None:
    names = sorted(where, key=where.__getitem__)
    rows = [dict(zip(names, r, strict=False))
            for r in csv.reader(io.StringIO(block.decode())) if r]
    _rows_to_acc(rows, acc, disc, path)  # type: ignore[arg-type]


def _read_jsonl(path: Path, acc: _Acc, disc: Discretiser | None) -> None:
    rows: list[dict[str, object]] = []
    with path.open("r", encoding="utf-8") as fh:
        for k, line in enumerate(fh, start=1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError as e:
                raise ModelValidationError(f"{path}:{k}: not JSON ({e.msg})") from None
            if not isinstance(rec, dict):
                raise ModelValidationError(f"{path}:{k}: expected a JSON object per line")
            rows.append(rec)
            if len(rows) >= 1 << 18:
                _rows_to_acc(rows, acc, disc, path)
                rows = []
    _rows_to_acc(rows, acc, disc, path)


def count_transitions(path: str | Path, *, discretiser: Discretiser | None = None
                      ) -> TransitionCounts:
    """Count (state, action, next state) triples and first states in a step log.

    Parameters
    ----------
    path : str or Path
        A ``.csv`` file with a header line, or a ``.jsonl``/``.ndjson``/``.json`` file with one
        JSON object per line.
    discretiser : Discretiser, optional
        Bins for continuous feature columns (``f`` and ``next_f``) replacing ``state`` and
        ``next_state``.

    Returns
    -------
    TransitionCounts

    Raises
    ------
    ModelValidationError
        On a missing column, a malformed row, a non-integer ``step`` or an empty log.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "log.csv")
    >>> with open(p, "w") as fh:
    ...     _ = fh.write("episode,step,state,action,next_state\\n1,0,a,go,G\\n")
    >>> c = count_transitions(p)
    >>> (c.states, c.count.tolist(), c.start_count.tolist())
    (('a', 'G'), [1], [1, 0])
    """
    p = Path(path)
    if not p.is_file():
        raise ModelValidationError(f"log {str(p)!r} not found; expected a CSV or JSON Lines file")
    acc = _Acc()
    if p.suffix.lower() in (".jsonl", ".ndjson", ".json"):
        _read_jsonl(p, acc, disc=discretiser)
    else:
        _read_csv(p, acc, discretiser)
    return acc.result()
