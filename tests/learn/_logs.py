"""Simulated step logs of a known chain (tests only)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: A three-state chain: from a, 0.5 -> G, 0.3 -> b, 0.2 -> a; from b, 0.25 -> G, 0.75 -> a.
P = np.array([[0.2, 0.3, 0.5], [0.75, 0.0, 0.25]])
NAMES = ("a", "b", "G")


def true_steps() -> np.ndarray:
    """Expected steps to G from a and b: solve (I - P_QQ) E = 1."""
    return np.linalg.solve(np.eye(2) - P[:, :2], np.ones(2))


def simulate(n_episodes: int, *, rng: np.random.Generator, horizon: int = 200
             ) -> tuple[np.ndarray, ...]:
    """Columns (episode, step, state, next_state) of logged runs from a or b (start 70 % a)."""
    s = np.where(rng.random(n_episodes) < 0.7, 0, 1)
    ep_all, st_all, s_all, t_all = [], [], [], []
    alive = np.arange(n_episodes)
    for k in range(horizon):
        if len(alive) == 0:
            break
        cur = s[alive]
        u = rng.random(len(alive))
        cum = np.cumsum(P[cur], axis=1)
        nxt = (u[:, None] > cum).sum(axis=1)
        ep_all.append(alive)
        st_all.append(np.full(len(alive), k))
        s_all.append(cur)
        t_all.append(nxt)
        s[alive] = nxt
        alive = alive[nxt != 2]
    return (np.concatenate(ep_all), np.concatenate(st_all), np.concatenate(s_all),
            np.concatenate(t_all))


def write_csv(path: Path, cols: tuple[np.ndarray, ...], *, shuffle: np.random.Generator | None = None
              ) -> Path:
    ep, st, s, t = cols
    order = shuffle.permutation(len(ep)) if shuffle is not None else np.arange(len(ep))
    names = np.array(NAMES)
    lines = ["episode,step,state,action,next_state"]
    lines += [f"e{ep[i]},{st[i]},{names[s[i]]},move,{names[t[i]]}" for i in order]
    path.write_text("\n".join(lines) + "\n")
    return path
