"""Benchmark: guaranteed planning over knowledge states, near-sensorless family (issue 3).

Prints the figure (n = 20: 2^20 - 1 non-goal knowledge states, wall time, knowledge states per
second, peak memory) and the comparison it names, measured in the same run: the vectorised bitset
planner against a plain-Python frozenset backchainer (the obvious implementation) at n = 12, and
their ratio.  Not collected by pytest.

Usage: python benchmarks/bench_planning.py [--n 20] [--n-ref 12]
"""

from __future__ import annotations

import argparse
import resource
import time
import tracemalloc
from collections import deque

import numpy as np

from jostle.model.builders import from_coo
from jostle.model.sparse import STAY_ACTION
from jostle.model.task import Task
from jostle.planning import attractor_plan, plan_guaranteed
from jostle.planning.families import near_sensorless


def adversarial_grid(N: int) -> Task:
    """N x N cells, goal (0, 0): "west" is deterministic; "south" lands on (x, y-1) or, at the
    adversary's choice, (x+1, y-1) (clipped).  Guaranteed labels: x + y via west/south moves."""
    x, y = np.divmod(np.arange(N * N, dtype=np.int64), N)
    s = np.arange(N * N, dtype=np.int64)
    parts = []
    w = x > 0
    parts.append((s[w], 0, 0, (x[w] - 1) * N + y[w]))
    so = y > 0
    parts.append((s[so], 1, 0, x[so] * N + y[so] - 1))
    parts.append((s[so], 1, 1, np.minimum(x[so] + 1, N - 1) * N + y[so] - 1))
    st = np.concatenate([p[0] for p in parts])
    ac = np.concatenate([np.full(len(p[0]), p[1]) for p in parts])
    ch = np.concatenate([np.full(len(p[0]), p[2]) for p in parts])
    nx = np.concatenate([p[3] for p in parts])
    keep = st != 0
    model = from_coo(N * N, 2, st[keep], ac[keep], ch[keep], nx[keep], np.ones(int(keep.sum())),
                     state_names=[str(k) for k in range(N * N)], action_names=["west", "south"])
    goal = np.zeros(N * N, dtype=bool)
    goal[0] = True
    return Task(f"adversarial-grid-{N}", model, goal, ~goal)


def python_backchain(task: Task) -> tuple[float, int]:
    """ℓ(K0) by breadth-first exploration and label iteration with frozensets (reference)."""
    m = task.model
    n = task.n_states
    goal = frozenset(int(i) for i in np.flatnonzero(task.goal))
    F: dict[tuple[int, int], frozenset[int]] = {}
    for p in range(m.n_pairs):
        a, s = int(m.pair_action[p]), int(m.pair_state[p])
        if a == STAY_ACTION or s in goal:
            continue
        out: set[int] = set()
        for r in range(int(m.pair_ptr[p]), int(m.pair_ptr[p + 1])):
            out.update(int(x) for x in m.row_entries(r)[0])
        F[(s, a)] = frozenset(out)
    _ = n
    k0 = frozenset(int(i) for i in np.flatnonzero(task.start))
    # goal recognition: posterior = prior minus the goal (the goal reading ends the task)
    succ: dict[frozenset[int], list[frozenset[int]]] = {}
    seen = {k0 - goal}
    queue = deque([k0 - goal])
    while queue:
        K = queue.popleft()
        if not K:
            succ[K] = []
            continue
        nxt = []
        for a in range(m.n_actions):
            if all((x, a) in F for x in K):
                P = frozenset().union(*(F[(x, a)] for x in K)) - goal
                nxt.append(P)
                if P not in seen:
                    seen.add(P)
                    queue.append(P)
        succ[K] = nxt
    label = {K: (0.0 if not K else float("inf")) for K in succ}
    changed = True
    while changed:
        changed = False
        for K, nx in succ.items():
            if nx:
                v = 1 + min(label[P] for P in nx)
                if v < label[K]:
                    label[K] = v
                    changed = True
    return label[k0 - goal], len(succ)


def corridor(n: int) -> Task:
    """A deterministic corridor 0 -> 1 -> ... -> n-1 (goal): n - 1 attractor layers of one state."""
    i = np.arange(n - 1)
    model = from_coo(n, 1, i, np.zeros_like(i), np.zeros_like(i), i + 1, np.ones(n - 1),
                     state_names=[str(k) for k in range(n)], action_names=["go"])
    goal = np.zeros(n, dtype=bool)
    goal[-1] = True
    return Task(f"corridor-{n}", model, goal, ~goal)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--n-ref", type=int, default=12)
    ap.add_argument("--grid", type=int, default=1000, help="side of the attractor grid")
    ap.add_argument("--corridor", type=int, default=200_000, help="length of the corridor")
    args = ap.parse_args()

    gt = adversarial_grid(args.grid)
    t0 = time.perf_counter()
    ap_ = attractor_plan(gt)
    t_att = time.perf_counter() - t0
    print(f"fully observable attractor, {gt.n_states:,} states ({gt.model.nnz:,} entries): "
          f"{t_att:.2f} s ({gt.n_states / t_att:,.0f} states/s), bound {ap_.bound:g}")

    ct = corridor(args.corridor)
    t0 = time.perf_counter()
    cp = attractor_plan(ct)
    t_small = time.perf_counter() - t0
    import jostle.planning.guaranteed as guaranteed

    saved = guaranteed._SMALL_LEVEL
    guaranteed._SMALL_LEVEL = 0  # every layer through the vectorised path
    try:
        t0 = time.perf_counter()
        cp0 = attractor_plan(ct)
        t_vec = time.perf_counter() - t0
    finally:
        guaranteed._SMALL_LEVEL = saved
    same = bool((cp.labels == cp0.labels).all() and (cp.action == cp0.action).all())
    print(f"corridor of {ct.n_states:,} states (one state per layer): small-layer path "
          f"{t_small:.2f} s vs every layer vectorised {t_vec:.2f} s: ratio {t_vec / t_small:.1f}x "
          f"(bound {cp.bound:g}, identical labels and actions: {same})")

    task = near_sensorless(args.n)
    tracemalloc.start()
    t0 = time.perf_counter()
    plan = plan_guaranteed(task)
    dt = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    g = plan.graph
    n_k = g.n_priors + g.n_posts
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"near-sensorless n={args.n}: label(K0) = {plan.bound:g}, {g.n_posts} posterior + "
          f"{g.n_priors} prior knowledge states ({int((~g.post_goal).sum())} non-goal "
          f"posteriors = 2^{args.n} - 1: {int((~g.post_goal).sum()) == 2 ** args.n - 1})")
    print(f"  vectorised bitset planner: {dt:.2f} s, {n_k / dt:,.0f} knowledge states/s, "
          f"peak traced memory {peak / 2**20:.0f} MiB, peak RSS {rss:.0f} MiB")

    ref_task = near_sensorless(args.n_ref)
    t0 = time.perf_counter()
    ref_label, ref_count = python_backchain(ref_task)
    t_ref = time.perf_counter() - t0
    t0 = time.perf_counter()
    ours = plan_guaranteed(ref_task)
    t_ours = time.perf_counter() - t0
    if ours.bound != ref_label:
        raise SystemExit(f"MISMATCH at n={args.n_ref}: ours {ours.bound}, reference {ref_label}")
    print(f"comparison at n={args.n_ref} (same label {ref_label:g}): plain-Python frozenset "
          f"backchaining {t_ref:.3f} s ({ref_count / t_ref:,.0f} states/s) vs vectorised "
          f"{t_ours:.3f} s ({(ours.graph.n_priors + ours.graph.n_posts) / t_ours:,.0f} states/s): "
          f"ratio {t_ref / t_ours:.1f}x")


if __name__ == "__main__":
    main()
