"""The shared AND-OR graph helpers (jostle.planning.andor) against brute-force loops."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import jostle.tasks
from jostle.errors import ParameterError
from jostle.planning import KnowledgeRow, explore_beliefs, explore_knowledge, plan_guaranteed
from jostle.planning.andor import UNLABELLED, intern_batch, worst_case_labels
from jostle.planning.families import near_sensorless, prime_clocks
from jostle.strategy.knowledge import KeyInterner

GRAPHS = [explore_knowledge(prime_clocks(2)), explore_knowledge(near_sensorless(4)),
          explore_beliefs(jostle.tasks.keys_in_the_dark(4, 2, variant="arrangements"))]


@pytest.mark.parametrize("g", GRAPHS, ids=["prime-clocks-2", "near-sensorless-4", "keys-4-2-beliefs"])
def test_edge_lookups_match_a_scan(g) -> None:  # type: ignore[no-untyped-def]
    na = int(g.act_action.max()) + 2  # one action id past the largest: never an edge
    for k in range(g.n_posts):
        lo, hi = int(g.act_ptr[k]), int(g.act_ptr[k + 1])
        for a in range(na):
            hits = [j for j in range(lo, hi) if g.act_action[j] == a]
            want = hits[0] if hits else -1
            assert g.act_edge(np.array([k]), np.array([a]))[0] == want
            assert g.act_target(np.array([k]), np.array([a]))[0] == (g.act_prior[want] if hits else -1)
    nr = int(g.sense_reading.max()) + 2
    for p in range(g.n_priors):
        lo, hi = int(g.sense_ptr[p]), int(g.sense_ptr[p + 1])
        for r in range(nr):
            hits = [j for j in range(lo, hi) if g.sense_reading[j] == r]
            assert g.sense_edge(np.array([p]), np.array([r]))[0] == (hits[0] if hits else -1)
    assert g.sense_edge(np.array([-1]), np.array([0]))[0] == -1
    assert (g.act_source == np.repeat(np.arange(g.n_posts), np.diff(g.act_ptr))).all()


def test_reachable_under_the_guaranteed_policy_is_a_plain_search() -> None:
    p = plan_guaranteed(near_sensorless(5))
    g = p.graph
    seen, todo = {0}, [0]
    posts: set[int] = set()
    while todo:  # prior -> every reading -> posterior -> the chosen action -> prior
        pr = todo.pop()
        for j in range(g.sense_ptr[pr], g.sense_ptr[pr + 1]):
            k = int(g.sense_post[j])
            if p.post_action[k] < 0 or k in posts:
                continue
            posts.add(k)
            for e in range(g.act_ptr[k], g.act_ptr[k + 1]):
                if g.act_action[e] == p.post_action[k] and int(g.act_prior[e]) not in seen:
                    seen.add(int(g.act_prior[e]))
                    todo.append(int(g.act_prior[e]))
    assert sorted(posts) == p.plan_posts().tolist()
    rows = p.table()
    assert all(isinstance(r, KnowledgeRow) for r in rows) and len(rows) == len(posts)
    d = rows[0].to_dict()
    assert d == {"knowledge": list(rows[0].knowledge), "action": rows[0].action,
                 "label": rows[0].label}
    task = near_sensorless(5)
    assert rows[0].action in task.action_names and set(d["knowledge"]) <= set(task.state_names)


def test_labels_and_mode_table_on_the_knowledge_graph() -> None:
    # ℓ(K0) = 2n - 2 on near-sensorless n (docs/planning.md); the labels satisfy the recursion
    g = explore_knowledge(near_sensorless(4))
    pl, po, pa = worst_case_labels(g, g.post_goal)
    assert pl[0] == 6
    for k in np.flatnonzero(pa >= 0):
        nxt = g.act_target(np.array([k]), np.array([pa[k]]))[0]
        assert po[k] == 1 + pl[nxt]
    for p in range(g.n_priors):
        lab = po[g.sense_post[g.sense_ptr[p]:g.sense_ptr[p + 1]]]
        assert pl[p] == (lab.max() if (lab != UNLABELLED).all() else UNLABELLED)
    # a policy entry that is no edge is reported, naming (action, posterior)
    na, nr = g.space.n_actions, g.space.n_readings
    k, a = next((k, a) for k in range(g.n_posts) for a in range(na)
                if a not in g.act_action[g.act_ptr[k]:g.act_ptr[k + 1]])
    policy = sp.csr_array((np.ones(1), ([k], [a])), shape=(g.n_posts, na))
    reached = g.sense_post.tolist().count(k) > 0
    _, missing = g.mode_table(policy, n_readings=nr, n_actions=na)
    assert reached and missing == (a, k)
    ok = sp.csr_array((np.ones(int((pa >= 0).sum())), (np.flatnonzero(pa >= 0), pa[pa >= 0])),
                      shape=(g.n_posts, na))
    table, missing = g.mode_table(ok, n_readings=nr, n_actions=na)
    assert missing is None and table.shape == (g.n_priors * nr, na * g.n_priors)


def test_intern_batch_reports_the_new_ids_and_first_positions() -> None:
    it = KeyInterner()
    it.intern(np.array([7], dtype=np.int64))
    ids, new, first = intern_batch(it, np.array([5, 7, 5, 9, 9, 3], dtype=np.int64))
    assert ids.tolist() == [1, 0, 1, 2, 2, 3]
    assert new.tolist() == [1, 2, 3] and first.tolist() == [0, 3, 5]


def test_check_int_is_the_one_integer_validator() -> None:
    with pytest.raises(ParameterError, match=r"max_states=0: expected an integer >= 1"):
        explore_knowledge(near_sensorless(3), max_states=0)
    with pytest.raises(ParameterError, match=r"max_beliefs=True: expected an integer"):
        explore_beliefs(jostle.tasks.three_state(probabilistic=True), max_beliefs=True)  # type: ignore[arg-type]
    g = explore_beliefs(jostle.tasks.three_state(probabilistic=True), max_beliefs=np.int64(10))  # type: ignore[arg-type]
    assert g.n_posts >= 1
