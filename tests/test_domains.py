"""Basic regions, joint-space domains and uniqueness domains: the minimum partition on small
graphs with known answers, rpr2 (one region per aspect over one domain), and the paper's 3-RPR
at the default preset, checked by 10,000 joint vectors uniform in the joint box with solve_dkm,
and its Q-side inventory (sheets) against its W-side one (fragments of WA - S_c)."""

import networkx as nx
import numpy as np
import pytest

from analyser import Options, analyse
from analyser.io.export import write_graphs
from analyser.sets.partition import min_partition


@pytest.mark.parametrize("nodes, labels, edges, groups", [
    ([0, 1, 2], "aba", [(0, 1), (1, 2)], 2),
    (list(range(6)), "abcabc", [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5)], 2),
    ([0, 1, 2, 3], "aabb", [(0, 2), (1, 3)], 2),
    ([0, 1, 2, 3], "abcd", [], 4),                        # no edges: singletons
    ([0, 1, 2, 3, 4], "abcda", [(0, 1), (1, 2), (2, 3), (3, 4), (4, 0)], 2),
    # a star whose leaves share labels: the centre joins one of each
    ([0, 1, 2, 3, 4], "xaabb", [(0, 1), (0, 2), (0, 3), (0, 4)], 3),
])
def test_min_partition_small_graphs(nodes, labels, edges, groups):
    label = dict(zip(nodes, labels))
    parts, exact = min_partition(nodes, label, edges)
    assert exact and len(parts) == groups
    assert sorted(v for p in parts for v in p) == sorted(nodes)          # a partition
    G = nx.Graph(edges)
    G.add_nodes_from(nodes)
    for p in parts:
        assert len({label[v] for v in p}) == len(p)                      # distinct labels
        assert nx.is_connected(G.subgraph(p))                            # connected


def test_greedy_partition_is_valid_beyond_the_exact_limit():
    rng = np.random.default_rng(0)
    G = nx.random_geometric_graph(60, 0.25, seed=1)
    label = {v: int(rng.integers(0, 6)) for v in G}
    parts, exact = min_partition(list(G), label, list(G.edges), exact_limit=10)
    assert not exact
    assert sorted(v for p in parts for v in p) == sorted(G)
    for p in parts:
        assert len({label[v] for v in p}) == len(p) and nx.is_connected(G.subgraph(p))
    counts = np.bincount(list(label.values()))
    assert len(parts) >= counts.max()                                    # the lower bound


def _zero_checks(c):
    for k in ("count_mismatch", "wrong_domain", "two_in_one_region", "two_in_one_uniqueness_domain",
              "w_q_disagreement"):
        assert c[k] == 0, (k, c["by_domain"][k], c["examples"][k])


def test_rpr2_one_region_per_aspect(rpr2):
    """Two mirror solutions (y > 0, y < 0) over one domain: 2 regions, the aspects, 2 uniqueness domains."""
    a = analyse(rpr2.robot, Options(depth=8, check_samples=2000), progress=False)
    d = a.domains
    assert [(j.solutions, j.solutions_per_aspect) for j in d.joint_domains if j.solutions] == [(2, (1, 1))]
    assert len(d.regions) == 2 and {r.aspect for r in d.regions} == {0, 1}
    assert len(d.uniqueness_domains) == 2 and all(len(u.regions) == 1 for u in d.uniqueness_domains)
    labelled = d.region >= 0
    aspect_of_region = np.array([r.aspect for r in d.regions])
    np.testing.assert_array_equal(aspect_of_region[d.region[labelled]], a.aspects.label[labelled])
    _zero_checks(a.checks)
    assert a.problems() == []


def test_rpr3_inventory(rpr3_default):
    """The paper's structure, measured: one 2-solution domain, three 4-solution domains and one
    6-solution domain (plus the two components of the joint box outside Q); as many regions per
    aspect as DKM solutions per aspect in every domain above 0.01 % of Q; 20 basic regions and
    6 uniqueness domains, 3 per aspect, meeting their lower bound. The band cuts one 4-solution
    domain in two near the limit rho1 = 10 (a thin 6-solution sliver ends there): a certified path
    joins them (see test_rpr3_neck_is_a_path_of_constant_count); without it, 24 regions."""
    a = rpr3_default
    d = a.domains
    by_count = sorted(j.solutions for j in d.joint_domains)
    assert by_count == [0, 0, 2, 4, 4, 4, 6]
    q_volume = a.joint_space.reachable_volume()
    for j in d.joint_domains:
        assert j.volume >= 1e-4 * q_volume
        assert j.regions_per_aspect == j.solutions_per_aspect           # both measured, neither forced
        assert sum(j.solutions_per_aspect) == j.solutions and j.count_disagreements == 0
    assert len(d.regions) == 20 and sum(r.aspect == 0 for r in d.regions) == 10
    assert len(d.uniqueness_domains) == 6 and d.lower_bound == (3, 3) and d.exact == (True, True)
    assert sum(u.aspect == 0 for u in d.uniqueness_domains) == 3


def test_rpr3_neck_is_a_path_of_constant_count(rpr3, rpr3_default):
    """The neck the analysis joined, checked by the DKM alone: its segment lies in the joined
    domain at both ends, and the DKM count is the domain's at 2,001 joint vectors along it (a path
    across g(S) would change it by 2). The other pairs of 4-solution domains are not joined."""
    from analyser.sets.sampling import dkm_solutions
    a = rpr3_default
    necks = a.necks["joined"]
    assert len(necks) == 1 and a.necks["pairs_not_certified"]
    k = necks[0]
    start, end = np.array(k["start"]), np.array(k["end"])
    assert a.joint_space.locate(np.array([start, end])).tolist() == [k["into"]] * 2
    count = {j.id: j.solutions for j in a.domains.joint_domains}[k["into"]]
    along = start + np.linspace(0, 1, 2001)[:, None] * (end - start)
    assert (dkm_solutions(rpr3, along).counts == count).all()
    assert k["dkm_counts_along"] == [count]


def test_rpr3_image_domains_name_the_joined_domains(rpr3, rpr3_default):
    """Each W leaf whose image lies in one domain names that domain in the joined numbering: the
    image of its centre lies there, where it lies in the joint box (boundary leaves: only part
    of the image does). S_c is found before the neck joins two domains: leaves of the smaller
    one named its old id, another domain's after the join."""
    a = rpr3_default
    assert a.necks["joined"]
    leaves = np.flatnonzero(a.image_domain >= 0)
    at_centre = a.joint_space.locate(rpr3.g(a.workspace.tree.centres(leaves)))
    in_box = at_centre != -2
    assert in_box.mean() > 0.5
    np.testing.assert_array_equal(at_centre[in_box], a.image_domain[leaves][in_box])


def test_a_band_that_cuts_a_domain_is_crossed_by_certified_paths(rpr2):
    """A slab of band cells laid across the joint box (no singular value there) cuts rpr2's
    domain in two; the neck search certifies segments across the slab and joins the halves back:
    the same domains with solutions as without the slab, and every join crosses the slab."""
    from analyser.sets.jointspace import build_domains
    from analyser.sets.necks import find_necks, join_domains
    from analyser.sets.sampling import measure_domains
    from analyser.sets.singular_image import mark_singular_image, singular_pieces
    from analyser.sets.tree import morton
    from analyser.sets.workspace import build_workspace
    from analyser.sets.domains import kept_domains

    rng = np.random.default_rng(0)
    ws = build_workspace(rpr2, 6, singular_depth=8)
    jlo, jhi = np.array(rpr2.robot.joint_limits, dtype=float).T
    fine = 9
    target = 0.15 * (jhi - jlo) / (1 << fine)
    lo, hi = ws.tree.bounds(ws.may_meet_singular)
    pieces = singular_pieces(rpr2, lo, hi, target)
    band = mark_singular_image(pieces, jlo, jhi, fine)

    def with_solutions(js):
        kept = kept_domains(js, 5e-5)
        counts = measure_domains(rpr2, js, kept, 3, rng)
        return kept, counts, sorted(int(counts.counts[d]) for d in kept if counts.counts[d] > 0)

    plain = build_domains(band, jlo, jhi, fine)
    res = 1 << fine
    col = res // 2 + 3
    slab = np.array([[c, j] for c in (col, col + 1) for j in range(res)])
    cut = build_domains(np.union1d(band, morton(slab, fine)), jlo, jhi, fine)
    _, _, want = with_solutions(plain)
    kept, counts, before = with_solutions(cut)
    assert len(before) > len(want)                      # the slab did cut a domain with solutions
    search = find_necks(rpr2, pieces, cut, counts, kept, target, rng)
    joined, joined_counts = join_domains(cut.with_counts(counts), counts, search.lut)
    kept2 = np.unique(search.lut[kept])
    assert sorted(int(joined_counts.counts[d]) for d in kept2 if joined_counts.counts[d] > 0) == want
    w = (jhi - jlo) / res
    x_slab = jlo[0] + np.array([col, col + 2]) * w[0]
    for k in search.necks:
        xs = sorted((k.start[0], k.end[0]))
        assert xs[0] < x_slab[0] and xs[1] > x_slab[1]    # across the slab
        assert k.dkm_counts == (int(counts.counts[k.domains[0]]),)


def test_a_segment_among_too_many_pieces_is_left_uncertified(rpr2):
    """certify_segments bounds its memory: a segment within reach of more than CROWDED x
    max_per_segment pieces is left uncertified, its pairs never listed (not taken for "no piece
    meets it"); the same segment, not crowded, is certified, its only neighbour missing it."""
    import analyser.sets.necks as necks
    from analyser.sets.necks import certify_segments
    from analyser.sets.singular_image import SingularPieces

    one = SingularPieces(z=np.array([[5.0, 5.0]]), G=0.01 * np.eye(2)[None], r=np.full((1, 2), 1e-3),
                         lo=np.array([[0.0, 0.0]]), hi=np.array([[0.1, 0.1]]), source=np.zeros(1, dtype=np.int64),
                         surface=np.zeros(1, dtype=np.int64),
                         evaluations=0)
    start, end = np.array([[4.0, 5.5]]), np.array([[6.0, 5.5]])    # 0.5 from the piece, which reaches 0.011
    lo, span, target = np.zeros(2), np.full(2, 10.0), np.full(2, 0.01)
    ok, at = certify_segments(rpr2, one, start, end, target, lo, span)
    assert ok[0] and at[0] == 0
    crowded, at = certify_segments(rpr2, one, start, end, target, lo, span, max_per_segment=0)
    assert not crowded[0] and at[0] == -1
    with pytest.MonkeyPatch.context() as mp:       # beyond the budget over all segments, likewise
        mp.setattr(necks, "PAIR_BUDGET", 0)
        assert not certify_segments(rpr2, one, start, end, target, lo, span)[0][0]


def test_a_pairs_segments_stop_at_its_first_certified_round(rpr2):
    """Segments of one group stop where the first of them is certified: the others, which only a
    later round would certify, are left uncertified; in groups of their own, each goes on."""
    from analyser.sets.necks import certify_segments
    from analyser.sets.singular_image import SingularPieces

    one = SingularPieces(z=np.array([[5.0, 5.0]]), G=0.01 * np.eye(2)[None], r=np.full((1, 2), 1e-3),
                         lo=np.array([[0.0, 0.0]]), hi=np.array([[0.1, 0.1]]), source=np.zeros(1, dtype=np.int64),
                         surface=np.zeros(1, dtype=np.int64),
                         evaluations=0)
    start, end = np.array([[4.0, 5.5], [4.0, 5.0]]), np.array([[6.0, 5.5], [6.0, 5.0]])   # clear; through it
    lo, span, target = np.zeros(2), np.full(2, 10.0), np.full(2, 0.01)
    ok, at = certify_segments(rpr2, one, start, end, target, lo, span)
    assert ok.all() and at[0] == 0 and at[1] > 0      # the second once the piece is cut again
    ok, at = certify_segments(rpr2, one, start, end, target, lo, span, group=np.array([7, 7]))
    assert ok.tolist() == [True, False] and at.tolist() == [0, -1]


def test_rpr3_shares(rpr3_default):
    s = rpr3_default.shares()
    assert s["w_in_neither_aspect"] <= 0.02
    assert s["q_band_cells"] <= 0.01


def test_rpr3_sampled_checks(rpr3_default):
    """10,000 joint vectors uniform in the joint box: outside the band, the DKM count equals the
    domain's, and no solution lies in a region of another domain, two in one region, or two in
    one uniqueness domain; the Q side's region of each solution is the W side's. No domain is
    exempted; the number inside the band is reported."""
    c = rpr3_default.checks
    assert c["samples"] == 10_000 and c["checked"] > 9800 and c["solutions"] > 25_000
    assert c["in_band"] + c["in_specks"] + c["checked"] == c["samples"]
    assert 0 < c["in_band"] < 200
    _zero_checks(c)
    assert c["q_side_labelled"] > 20_000


def test_rpr3_domains_hold_the_oracles_counts_on_a_grid(rpr3_default):
    """Every node of a 64^3 grid of the joint box (262,144 joint vectors) that lies in a
    joint-space domain has that domain's count by the elimination oracle (tests/oracle_rpr3.py,
    not analyser's DKM); the few the oracle itself cannot decide (a root near the unit circle)
    apart. A band with a gap, where a domain leaks across g(S), or a count measured wrong would
    fail here: on the 128^3 grid (2 million joint vectors) no node disagrees either."""
    import oracle_rpr3
    a = rpr3_default
    lo, hi = np.array(a.robot.joint_limits, dtype=float).T
    axis = (np.arange(64) + 0.5) / 64
    q = lo + np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3) * (hi - lo)
    counts, ambiguous = oracle_rpr3.count_solutions(q)
    where = a.joint_space.locate(q)
    count_of = {j.id: j.solutions for j in a.domains.joint_domains}
    in_domain = np.isin(where, list(count_of))
    expected = np.array([count_of.get(int(d), -1) for d in where])
    assert in_domain.mean() > 0.98 and ambiguous.mean() < 1e-3
    assert set(where[in_domain]) == set(count_of)                 # every domain holds grid nodes
    wrong = in_domain & ~ambiguous & (counts != expected)
    assert wrong.sum() == 0, q[wrong][:5]


def test_rpr3_w_side_agrees_with_q_side(rpr3_default):
    """Every region of the sheets has W fragments, no fragment holds two regions, no loop
    permutes the sheets, and the region adjacency is the same on both sides."""
    d = rpr3_default.domains
    assert all(r.fragments >= 1 and r.volume > 0 for r in d.regions)
    assert d.disagreements == ()
    assert set(d.adjacency) == set(d.w_adjacency) and len(d.adjacency) > 20
    assert rpr3_default.problems() == []


def test_graph_exports(tmp_path, rpr3_fast):
    d = rpr3_fast.domains
    paths = write_graphs(d, tmp_path)
    assert {p.name for p in paths} == {"region_graph.graphml", "region_graph.json",
                                      "bijection_graph.graphml", "bijection_graph.json"}
    G = nx.read_graphml(tmp_path / "region_graph.graphml")
    assert G.number_of_nodes() == len(d.regions) and G.number_of_edges() == len(d.adjacency)
    B = nx.read_graphml(tmp_path / "bijection_graph.graphml")
    assert B.number_of_nodes() == len(d.regions) + len(d.joint_domains)
    assert all(B.degree(f"R{r.id}") == 1 for r in d.regions)


def test_a_loop_that_permutes_sheets_is_reported(monkeypatch, rpr2):
    """Theorem 1's gap is found, not assumed away: when a loop brings the sheets back permuted
    (injected here into the first matching, the loops'), the orbit joins them, the domain has
    fewer regions in an aspect than DKM solutions there, and the analysis says so."""
    from analyser.sets import sheets as sheets_module
    real_same, real_match = sheets_module._same, sheets_module._match
    state = {"same": True, "match": True}

    def same(robot, X, Y):
        out = real_same(robot, X, Y)
        if state["same"]:        # the loops' identity check: the first loop's two sheets are not "the same"
            state["same"] = False
            assert out[:2].all()
            out = out.copy()
            out[:2] = False
        return out

    def match(robot, X, S):
        out = real_match(robot, X, S)
        if state["match"]:       # and their full matching comes back swapped
            state["match"] = False
            out = out.copy()
            out[[0, 1]] = out[[1, 0]]
        return out

    monkeypatch.setattr(sheets_module, "_same", same)
    monkeypatch.setattr(sheets_module, "_match", match)
    a = analyse(rpr2.robot, Options(depth=6, check_samples=200), progress=False)
    kinds = {x["kind"] for x in a.domains.disagreements}
    assert {"loop_permutes_sheets", "regions_differ_from_dkm_count"} <= kinds
    assert any("regions_differ_from_dkm_count" in p for p in a.problems())


@pytest.mark.slow
def test_rpr3_inventory_one_level_deeper(rpr3, rpr3_default):
    """The inventory does not depend on the resolution: one level deeper, the same domains by DKM
    count, with volumes within 2 %, and the same regions and uniqueness domains."""
    deeper = analyse(rpr3.robot, Options(depth=8), progress=False)
    a, b = rpr3_default.domains, deeper.domains
    assert sorted(j.solutions for j in a.joint_domains) == sorted(j.solutions for j in b.joint_domains)
    for ja, jb in zip(sorted(a.joint_domains, key=lambda j: -j.volume), sorted(b.joint_domains, key=lambda j: -j.volume)):
        assert ja.solutions == jb.solutions and abs(ja.volume - jb.volume) <= 0.02 * jb.volume
    assert len(a.regions) == len(b.regions) and len(a.uniqueness_domains) == len(b.uniqueness_domains)
    _zero_checks(deeper.checks)


def test_a_segment_across_an_edge_of_gs_domain_is_not_certified():
    """A segment across the image of an edge of g's domain (the 2-PRR's leg 1 square to its
    guide, y = l1: the boundary of Q inside the joint box) stays uncertified round after round:
    its pieces are cut again as pieces of that edge, not as pieces of S (where det A is far from
    0 and they would vanish, joining a domain to the empty side of Q's boundary). The DKM, in
    the working mode, finds a solution at one end of the segment and none at the other."""
    from analyser import compile_robot, load_robot, solve_dkm
    from analyser.sets.necks import certify_segments
    from analyser.sets.singular_image import singular_pieces

    kin = compile_robot(load_robot("prr2"))          # mode 0: rho1 = x - sqrt(l1^2 - y^2), ...
    X = np.array([2.0, 10.0])                         # on leg 1's edge, |y| = l1
    q0 = np.array([2.0, 10.0 - np.sqrt(96.0)])        # g there
    none = np.empty((0, 2))
    pieces = singular_pieces(kin, none, none, np.full(2, 1e-3), edge_boxes=(X[None] - 0.05, X[None] + 0.05))
    assert len(pieces) and set(pieces.surface.tolist()) == {1}
    start, end = q0[None] - [[0.0, 0.2]], q0[None] + [[0.0, 0.2]]
    lo, hi = np.array(kin.robot.joint_limits, dtype=float).T
    ok, at = certify_segments(kin, pieces, start, end, np.full(2, 1e-3), lo, hi - lo, rounds=4)
    assert not ok[0] and at[0] == -1
    in_mode = []
    for q in (start[0], end[0]):
        poses = solve_dkm(kin, q).poses
        in_mode.append(int(kin.in_mode(np.repeat(q[None], len(poses), 0), poses).sum()) if len(poses) else 0)
    assert sorted(in_mode) == [0, 1]


def test_a_neck_search_over_no_domain_relabels_nothing():
    """With no joint-space domain (a band that covers the joint box, as a robot whose image of S
    is not resolved), the relabelling keeps the ids (all 'no domain') instead of failing, so that
    the analysis goes on to report the problem in its summary."""
    from analyser.sets.necks import NeckSearch
    empty = NeckSearch(necks=(), pairs=0, segments=0, uncertified=(), lut=np.zeros(0, dtype=np.int64))
    assert np.array_equal(empty.relabel(np.array([-1, -1, -2])), [-1, -1, -2])
    some = NeckSearch(necks=(), pairs=0, segments=0, uncertified=(), lut=np.array([0, 0, 1]))
    assert np.array_equal(some.relabel(np.array([2, -1, 1])), [1, -1, 0])
