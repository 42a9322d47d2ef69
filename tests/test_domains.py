"""Basic regions, joint-space domains and uniqueness domains: the minimum partition on small
graphs with known answers, rpr2 (one region per aspect), and the paper's 3-RPR checked by
sampling 10,000 joint vectors with solve_dkm."""

import networkx as nx
import numpy as np
import pytest

from analyser import Options, analyse
from analyser.sets.checks import check_domains
from analyser.sets.partition import min_partition
from analyser.io.export import write_graphs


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


def test_rpr2_one_region_per_aspect(rpr2):
    a = analyse(rpr2.robot, Options(depth=8), progress=False)
    d = a.domains
    assert len(d.regions) == 2 and {r.aspect for r in d.regions} == {0, 1}
    assert len(d.joint_domains) == 1 and d.joint_domains[0].solutions == 2 == d.joint_domains[0].dkm_solutions
    assert len(d.uniqueness_domains) == 2 and all(len(u.regions) == 1 for u in d.uniqueness_domains)
    # the uniqueness domains are the aspects
    members = d.uniqueness_domain >= 0
    aspect_of_ud = {u.id: u.aspect for u in d.uniqueness_domains}
    np.testing.assert_array_equal(np.vectorize(aspect_of_ud.get)(d.uniqueness_domain[members]), a.aspects.label[members])
    assert (a.aspects.label[~members] < 0).all()
    c = a.checks
    assert c["count_mismatch"] == c["wrong_domain"] == c["two_in_one_region"] == 0
    assert c["two_in_one_uniqueness_domain"] == 0


def test_rpr3_domains_and_uniqueness_domains(rpr3_default):
    d = rpr3_default.domains
    sols = sorted({jd.solutions for jd in d.joint_domains if jd.volume > 100})
    assert sols == [2, 4, 6]                                             # the paper's 2, 4 and 6
    for jd in d.joint_domains:
        if jd.volume > 100:                                              # resolved domains
            assert jd.solutions == jd.dkm_solutions
            assert jd.solutions_per_aspect[0] == jd.solutions_per_aspect[1] == jd.solutions // 2
    assert len(d.uniqueness_domains) == 6                                        # the paper's six
    assert d.lower_bound == (3, 3) and d.exact == (True, True)
    assert sum(1 for u in d.uniqueness_domains if u.aspect == 0) == 3
    total = sum(u.volume for u in d.uniqueness_domains)
    assert total <= rpr3_default.workspace.volume()


def test_rpr3_sampled_checks(rpr3, rpr3_default):
    """10,000 joint vectors one joint cell clear of g(S): solution counts equal the number of
    coincident basic components, solutions fall in distinct regions of the right domain, and
    no uniqueness domain holds two. Mismatches may only come from domains the tree under-resolves
    (fewer regions found than solve_dkm counts), which the summary shows."""
    a = rpr3_default
    rep = check_domains(rpr3, a.workspace, a.joint_space, a.domains, 10_000, 1, np.random.default_rng(3),
                        examples=1000)
    assert rep["samples"] == 10_000 and rep["solutions"] > 25_000
    assert rep["wrong_domain"] == 0
    assert rep["two_in_one_region"] == 0
    assert rep["two_in_one_uniqueness_domain"] == 0
    under = {jd.id for jd in a.domains.joint_domains if jd.solutions != jd.dkm_solutions}
    assert all(e["domain"] in under for e in rep["examples"]["count_mismatch"])
    assert {int(d) for d in rep["by_domain"]["count_mismatch"]} <= under
    assert rep["count_mismatch"] < 0.01 * rep["samples"]
    assert rep["unresolved"] < 0.3 * rep["samples"]                      # solutions inside the S_c band


def test_graph_exports(tmp_path, rpr3_default):
    paths = write_graphs(rpr3_default.domains, tmp_path)
    assert {p.name for p in paths} == {"region_graph.graphml", "region_graph.json",
                                      "bijection_graph.graphml", "bijection_graph.json"}
    G = nx.read_graphml(tmp_path / "region_graph.graphml")
    assert G.number_of_nodes() == len(rpr3_default.domains.regions)
    B = nx.read_graphml(tmp_path / "bijection_graph.graphml")
    assert B.number_of_nodes() == len(rpr3_default.domains.regions) + len(rpr3_default.domains.joint_domains)
    assert all(B.degree(f"R{r.id}") == 1 for r in rpr3_default.domains.regions)


def test_a_region_holding_two_solutions_is_split(rpr3):
    """Theorem 1 assumes simply connected domains: where a region holds two solutions of one
    joint vector, find_domains cuts it in two between them, and the partition stays one."""
    from analyser.sets.domains import find_domains
    a = analyse(rpr3.robot, Options(depth=6, check_samples=200), progress=False)
    d = find_domains(a.workspace, a.aspects, a.image_domain, a.joint_space)
    big = max(d.regions, key=lambda r: r.volume)
    leaves = np.flatnonzero(d.region == big.id)
    c = a.workspace.tree.centres(leaves)
    far = leaves[np.argmax(np.linalg.norm(c - c[0], axis=1))]
    split = find_domains(a.workspace, a.aspects, a.image_domain, a.joint_space, splits=[(leaves[0], far)])
    assert split.split_regions == 1
    assert len(split.regions) + len(split.slivers) == len(d.regions) + len(d.slivers) + 1
    r0, r1 = split.region[leaves[0]], split.region[far]
    assert r0 != r1 and r0 >= 0 and r1 >= 0
    np.testing.assert_array_equal(np.isin(split.region, [r0, r1]), d.region == big.id)
    jd = next(j for j in split.joint_domains if j.id == big.domain)
    assert jd.solutions == next(j for j in d.joint_domains if j.id == big.domain).solutions + 1


def test_analyse_splits_the_regions_the_checks_find_double_covered(monkeypatch, rpr2):
    from analyser import analysis
    from analyser.sets import checks
    calls = []

    def fake_checks(kin, ws, js, domains, *args, **kwargs):
        report = checks.check_domains(kin, ws, js, domains, *args, **kwargs)
        if not calls:  # pretend that the first check found two solutions in region 0
            leaves = np.flatnonzero(domains.region == 0)
            report["two_in_one_region"] = 1
            report["double_covered_leaves"] = [(int(leaves[0]), int(leaves[-1]))]
        calls.append(report)
        return report

    monkeypatch.setattr(analysis, "check_domains", fake_checks)
    a = analyse(rpr2.robot, Options(depth=7), progress=False)
    assert len(calls) == 2 and a.domains.split_regions == 1
    assert len(a.domains.regions) + len(a.domains.slivers) == 3
    assert a.checks is calls[-1]
