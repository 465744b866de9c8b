"""ProbeTwoPoints: push `behind` m short of the foothold, where a follower foot will stand,
then on the foothold itself; stand on it only if both held. Made of ProbeStep's pieces."""

from py_trees.common import Status

from bt_probe import Port, WalkBehaviour
from bt_probe.behaviours import probing as p
from bt_probe.behaviours.manoeuvres import Task, on_ground
from bt_probe.collapse.threshold import ThresholdDetector
from bt_probe.walk import blackboard_schema as bb


class ProbeTwoPoints(WalkBehaviour):
    PORTS = (
        Port("leg", "input", str, description="the probing leg"),
        Port("behind", "input", float, 0.02, "how far short of the foothold to push first (m)"),
    )
    WRITES = (bb.FOOTHOLDS, bb.PROBES, bb.STEPS)

    def run(self) -> Task:
        w, leg = self.walker, self.port("leg")
        i, target = w.robot.index(leg), p.probe_target(w, leg)
        if (yield from p.pose_for_probe(w, i, target)) != Status.SUCCESS:
            return Status.FAILURE
        forces = []
        for xy in (target - self.port("behind") * w.ledger.heading, target):
            point, force = on_ground(xy), p.target_force(w, i, xy)
            if not p.reachable(w, i, point):
                return Status.FAILURE
            yield from p.lift_over(w, i, point)
            profile = yield from p.push(w, i, point, force)
            verdict = p.decide(ThresholdDetector(), profile, force, 0.5)
            record = p.probe_record(w, leg, "primary", xy, force, verdict, profile)
            self.blackboard.get(bb.PROBES).append(record)
            if not verdict.held:
                w.ledger.record_probe(leg, xy, collapsed=True, force=verdict.max_force)
                yield from p.lift_clear(w, i, point)
                return Status.FAILURE
            forces.append(verdict.max_force)
        yield from p.stand_on(w, i, point)
        w.ledger.move(leg, w.ledger.record_probe(leg, target, False, min(forces)).id, target)
        self.count_step()
        return Status.SUCCESS
