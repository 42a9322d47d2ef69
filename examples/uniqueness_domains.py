"""The uniqueness domains of the 3-RPR, from Python: a research script to start from.

    python examples/uniqueness_domains.py [depth]

Runs the analysis, prints the joint-space domains and the uniqueness domains, exports the
region adjacency graph and reads it back with networkx, and plans the paper's
assembly-mode changing trajectory between Table 1's solutions 2 and 3.
"""

import sys
from pathlib import Path

import networkx as nx

from analyser import compile_robot, load_robot
from analyser import Options, analyse
from analyser.io.export import write_graphs
from analyser.paths import find_path

depth = int(sys.argv[1]) if len(sys.argv) > 1 else 7
robot = load_robot("rpr3")
result = analyse(robot, Options(depth=depth))
print(result.summary_text())

d = result.domains
for jd in d.joint_domains:
    print(f"D{jd.id}: {jd.solutions} solutions, regions {jd.regions}, volume {jd.volume:.1f}")
for u in d.uniqueness_domains:
    print(f"uniqueness domain {u.id} in WA{u.aspect + 1}: regions {u.regions}, volume {u.volume:.1f}")

out = Path("out") / "example"
out.mkdir(parents=True, exist_ok=True)
write_graphs(d, out)
G = nx.read_graphml(out / "region_graph.graphml")
print(f"region graph: {G.number_of_nodes()} regions, {G.number_of_edges()} adjacencies across S_c")

path = find_path(result, compile_robot(robot), [14.98, 15.38, 12.0], 2, 3)
counts = {jd.id: jd.solutions for jd in d.joint_domains}
print("path 2 -> 3:", "found" if path.found else path.reason,
      "; domains crossed:", " -> ".join(f"D{k} ({counts.get(k)})" for k in path.domains))
