"""Script bt_probe from Python: check a tree, walk it, read what the walk recorded."""

import tempfile
from pathlib import Path

import bt_probe

# A tree file is checked against every registered node: a list of file:line problems.
assert bt_probe.validate(["probe_walk"]) == []
tree = bt_probe.load_tree("probe_walk")  # a shipped tree's name, or a path to yours
print(f"{tree.main_id} from {tree.files[0].name}; {len(bt_probe.default_registry().names())} nodes")

# Walk the ideal kinematic robot over a testbed whose primary and alternative footholds
# both give way: it must stop, standing safely, after detecting both collapses.
walk = bt_probe.run_walk("probe_walk", testbed="double-collapse", seed=3)
assert walk.outcome == "stopped", walk.record["reason"]
assert walk.result.collapses_detected == walk.result.collapses_encountered == 2
for probe in walk.probes:  # each spot of a foothold, in the order pushed (behind_m < 0: ahead)
    force = probe.features[0] if probe.features else 0.0
    spot = f"{100 * probe.behind_m:+5.1f} cm behind"
    print(f"{probe.leg} {probe.foothold:11} {spot} {probe.outcome:9} max force {force:5.1f} N")
states = [f.state for f in walk.footholds]
print("footholds:", {s: states.count(s) for s in sorted(set(states))})

# The run directory, written whole: result.json, record.json, ticks.json, series.npz.
out = walk.write(Path(tempfile.mkdtemp()) / "double-collapse").path
print("written to", out)
