"""Task families with a size n for the complexity results of thesis §3.13 (constructions ours).

The thesis's own constructions for §3.13.3-§3.13.6 were not found (thesis-notes.md §3.13); the
families here are ours and named as such:

* :func:`near_sensorless` (ours): a Černý-style synchronising system with a "finish" action; every
  non-empty subset of its n non-goal states is a reachable knowledge state, so guaranteed planning
  explores 2^n - 1 knowledge states (the planning benchmark, n = 20).
* :func:`combination_lock` (ours, after thesis-notes.md §3.10 (d)): n binary choices in a row must
  all be right and any error resets to the start; random play takes 2^(n+1) - 2 expected steps
  against n for the known plan: a family where randomization cannot help.
* :func:`prime_clocks` (ours): m clocks of the first m prime periods; the guaranteed strategy must
  wait until all are aligned, lcm = the primorial (exponential in m), while guessing one state
  needs at most ``p_m`` steps per trial, so guessing takes polynomial expected time: a family
  where randomization turns an exponential guaranteed time into a polynomial expected one.
* :func:`subset_elimination` (ours): exponential-sized backchaining: the planner labels all
  2^n - 1 non-empty subsets although the plan takes n steps.
* :func:`odometer` (ours): an odometer-like counting task: only the lowest digit of a d-digit
  odometer is visible, so the knowledge state must count through the hidden digits.

Closed forms are given for tests and the report; results always come from the analysis engine.
"""

from __future__ import annotations

import numpy as np

from jostle.errors import ParameterError
from jostle.model.builders import from_coo
from jostle.model.task import Sensor, Task

__all__ = ["PRIMES", "combination_lock", "near_sensorless", "odometer", "prime_clocks",
           "subset_elimination"]

#: The first primes, the clock periods of :func:`prime_clocks`.
PRIMES = (2, 3, 5, 7, 11, 13, 17, 19)


def _check_n(n: object, lo: int, hi: int) -> int:
    if not isinstance(n, int) or isinstance(n, bool) or not lo <= n <= hi:
        raise ParameterError(f"n={n!r}: expected an integer in {lo}..{hi}")
    return n


def near_sensorless(n: int) -> Task:
    """A near-sensorless task whose reachable knowledge states are all 2^n - 1 subsets (ours).

    States ``0..n-1`` and the goal ``G``; goal recognition only; K0 = {0, ..., n-1}.  Actions
    (all deterministic, applicable everywhere):

    * ``rotate``: i -> i + 1 (mod n);
    * ``merge``: 1 -> 0, every other state stays (Černý's second letter);
    * ``finish``: 0 -> G, every other state stays.

    After an unsuccessful ``finish`` the knowledge state loses state 0, and rotations move any
    state to position 0, so every non-empty subset is reachable; a guaranteed strategy exists
    (e.g. ``finish, rotate`` repeated n times: 2n - 1 steps).

    Parameters
    ----------
    n : int
        Number of non-goal states, 2..30.
    """
    n = _check_n(n, 2, 30)
    i = np.arange(n, dtype=np.int64)
    g = n
    rot = (i + 1) % n
    mer = np.where(i == 1, 0, i)
    fin = np.where(i == 0, g, i)
    s = np.concatenate([i, i, i])
    a = np.repeat(np.arange(3), n)
    t = np.concatenate([rot, mer, fin])
    model = from_coo(n + 1, 3, s, a, np.zeros_like(s), t, np.ones(len(s)),
                     state_names=[str(k) for k in range(n)] + ["G"],
                     action_names=["rotate", "merge", "finish"])
    goal = np.zeros(n + 1, dtype=bool)
    goal[g] = True
    return Task(f"near-sensorless-n{n}", model, goal, ~goal)


def combination_lock(n: int, *, combination: str | None = None) -> Task:
    """A combination lock of n binary digits (ours, after thesis-notes.md §3.10 (d)).

    States ``0..n-1`` (digits entered correctly so far) and the goal ``open``; at state i the
    actions ``press0`` and ``press1`` advance to i + 1 when they match digit i of the combination
    and reset to 0 otherwise; goal recognition only; K0 = {0}.  The known plan takes n steps;
    uniform random play takes ``E_0 = 2^(n+1) - 2`` (from ``E_i = 1 + (E_{i+1} + E_0)/2``).

    Parameters
    ----------
    n : int
        Number of digits, 1..40.
    combination : str, optional
        The digits ("0"/"1", length n); default alternating "1010...".
    """
    n = _check_n(n, 1, 40)
    combo = combination if combination is not None else "".join("10"[k % 2] for k in range(n))
    if len(combo) != n or set(combo) - {"0", "1"}:
        raise ParameterError(
            f"combination={combination!r}: expected a string of {n} digits 0/1")
    digit = np.array([int(c) for c in combo], dtype=np.int64)
    i = np.arange(n, dtype=np.int64)
    s = np.concatenate([i, i])
    a = np.repeat(np.arange(2), n)
    right = a == np.concatenate([digit, digit])
    t = np.where(right, s + 1, 0)
    model = from_coo(n + 1, 2, s, a, np.zeros_like(s), t, np.ones(len(s)),
                     state_names=[str(k) for k in range(n)] + ["open"],
                     action_names=["press0", "press1"])
    goal = np.zeros(n + 1, dtype=bool)
    goal[n] = True
    start = np.zeros(n + 1, dtype=bool)
    start[0] = True
    return Task(f"combination-lock-n{n}", model, goal, start)


def prime_clocks(m: int) -> Task:
    """m clocks with the first m prime periods; only a synchronised "finish" succeeds (ours).

    States ``c{i}.{j}`` (clock i at position j, 0 <= j < p_i) and the goal ``G``; goal
    recognition only; K0 = {c{i}.1 : every i} (the adversary picks which clock the robot is on).
    Actions, applicable everywhere:

    * ``tick``: position j -> j + 1 (mod p_i) on the robot's clock;
    * ``finish``: from position 0 -> G; from any other position the adversary may put the robot
      at any non-goal state (a set-valued outcome: the knowledge state is lost).

    Closed forms (derived for the tests): the only guaranteed strategy ticks until every clock is
    at 0 and finishes, ℓ(K0) = lcm(p_1..p_m) = p_1 ... p_m (a finish before alignment makes the
    knowledge state the whole clock set, from which alignment is impossible).  From one known
    state a plan takes at most p_m steps, so guess-and-commit with singleton covers has
    E[T] <= M k <= (Σ p_i) p_m, polynomial in m (the number of states is Σ p_i + 1).

    Parameters
    ----------
    m : int
        Number of clocks, 1..8.
    """
    m = _check_n(m, 1, len(PRIMES))
    ps = PRIMES[:m]
    names = [f"c{i}.{j}" for i, p in enumerate(ps) for j in range(p)]
    n = len(names)
    off = np.concatenate([[0], np.cumsum(ps)]).astype(np.int64)
    clock = np.repeat(np.arange(m), ps)
    pos = np.arange(n) - off[clock]
    period = np.asarray(ps, dtype=np.int64)[clock]
    s_l: list[np.ndarray] = []
    a_l: list[np.ndarray] = []
    c_l: list[np.ndarray] = []
    t_l: list[np.ndarray] = []
    idx = np.arange(n, dtype=np.int64)
    s_l.append(idx)
    a_l.append(np.zeros(n, np.int64))
    c_l.append(np.zeros(n, np.int64))
    t_l.append(off[clock] + (pos + 1) % period)
    at0 = idx[pos == 0]
    s_l.append(at0)
    a_l.append(np.ones(len(at0), np.int64))
    c_l.append(np.zeros(len(at0), np.int64))
    t_l.append(np.full(len(at0), n))
    off0 = idx[pos != 0]
    # one point-mass row per possible landing state: the adversary picks
    s_l.append(np.repeat(off0, n))
    a_l.append(np.ones(len(off0) * n, np.int64))
    c_l.append(np.tile(np.arange(n), len(off0)))
    t_l.append(np.tile(np.arange(n), len(off0)))
    s = np.concatenate(s_l)
    model = from_coo(n + 1, 2, s, np.concatenate(a_l), np.concatenate(c_l), np.concatenate(t_l),
                     np.ones(len(s)), state_names=[*names, "G"], action_names=["tick", "finish"])
    goal = np.zeros(n + 1, dtype=bool)
    goal[n] = True
    start = np.zeros(n + 1, dtype=bool)
    start[off[:-1] + 1] = True  # position 1 of every clock
    return Task(f"prime-clocks-m{m}", model, goal, start)


def subset_elimination(n: int) -> Task:
    """Exponential-sized backchaining: 2^n - 1 knowledge states for a plan of n steps (ours).

    States ``0..n-1`` and the goal ``G``; goal recognition only; K0 = {0, ..., n-1}.  Action
    ``try{i}`` takes state i to G and leaves every other state where it is.  After trying a set
    ``S`` of doors without success the knowledge state is ``K0 \\ S``, so *every* non-empty
    subset is a reachable knowledge state and backchaining over knowledge states labels
    2^n - 1 non-goal posteriors (plus as many priors), although the guaranteed plan (try every
    door once) takes only n steps and the fully observable task needs one.  Unlike
    :func:`near_sensorless`, the exponential size is in the search, not in the plan: the plan
    visits n knowledge states.

    Closed forms (derived): ℓ(K0) = n; the explored non-goal posteriors are exactly the 2^n - 1
    non-empty subsets; uniform random play takes E = n from every start (each try hits the
    true door with probability 1/n: a geometric time).

    Parameters
    ----------
    n : int
        Number of doors, 1..20.
    """
    n = _check_n(n, 1, 20)
    i = np.arange(n, dtype=np.int64)
    s = np.tile(i, n)
    a = np.repeat(i, n)
    t = np.where(s == a, n, s)
    model = from_coo(n + 1, n, s, a, np.zeros_like(s), t, np.ones(len(s)),
                     state_names=[str(k) for k in range(n)] + ["G"],
                     action_names=[f"try{k}" for k in range(n)])
    goal = np.zeros(n + 1, dtype=bool)
    goal[n] = True
    return Task(f"subset-elimination-n{n}", model, goal, ~goal)


def odometer(d: int, base: int = 2) -> Task:
    """An odometer-like counting task: the robot must count past hidden digits (ours).

    States ``v = 0..N-1`` (N = base^d), the value of a d-digit odometer, and the goal ``G``; the
    sensor shows only the lowest digit ``v mod base``; K0 = every value.  Actions:

    * ``inc``: v -> v + 1 (mod N), the odometer advances with carries into the hidden digits;
    * ``finish``: at v = 0 -> G; elsewhere nothing happens (the failure is seen as "not in the
      goal").

    The robot never sees the hidden digits, so a guaranteed strategy must *count*: its knowledge
    state is the set of values consistent with the readings and failed finishes, and it acts as a
    counter over the N / base candidates.  Closed form (derived for the tests): the strategy
    "inc until the lowest digit reads 0, finish, then (inc ``base`` times, finish) repeatedly"
    has worst case ``base + (base^(d-1) - 1)(base + 1)`` steps (worst start: lowest digit 1), which is
    what the planner finds: exponential in the number of digits d.  Guessing one value
    (M = base^(d-1) candidates after the first reading, k <= N) is no faster in the worst case;
    the family shows a counting task where the knowledge state itself is the odometer.

    Parameters
    ----------
    d : int
        Number of digits, 1..12.
    base : int
        Digit base, 2..10 (N = base^d at most 4096 states).
    """
    d = _check_n(d, 1, 12)
    base = _check_n(base, 2, 10)
    N = base ** d
    if N > 4096:
        raise ParameterError(f"odometer(d={d}, base={base}): {N} states; expected at most 4096")
    v = np.arange(N, dtype=np.int64)
    s = np.concatenate([v, v])
    a = np.repeat(np.arange(2), N)
    t = np.concatenate([(v + 1) % N, np.where(v == 0, N, v)])
    model = from_coo(N + 1, 2, s, a, np.zeros_like(s), t, np.ones(len(s)),
                     state_names=[str(k) for k in range(N)] + ["G"],
                     action_names=["inc", "finish"])
    goal = np.zeros(N + 1, dtype=bool)
    goal[N] = True
    # the visible wheel: reading "low{v mod base}"; the goal has its own reading "goal"
    readings = (*(f"low{j}" for j in range(base)), "goal")
    sensor = Sensor("sets", readings, np.arange(N + 2), np.arange(N + 2),
                    np.concatenate([v % base, [base]]), np.ones(N + 1))
    return Task(f"odometer-d{d}-b{base}", model, goal, ~goal, sensor)
