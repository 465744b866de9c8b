"""`bt-probe emulate`: the robot's MX-106(2.0) servos on a pseudo-terminal (Protocol 2.0).

Prints the pty path on the first line of stdout and serves until SIGINT or SIGTERM (or, with
`--exit-on-close`, until the client that talked to it closes the pty). With `--physics NAME`
the joints are a simulated robot's: any backend of the table with ground truth and limp
joints (PyBullet ships with both), standing where a walk with the same options starts
(`bt_probe.walk.gait.start_pose`); `--truth-out FILE` gets the ground truth (fall, collapses,
body pose, simulated time) as JSON on exit, written whole. This is the runner layer: it joins
a backend to the emulated bus (`bt_probe.dxl`, which imports no simulator).
"""

from __future__ import annotations

import argparse
import signal
from typing import TYPE_CHECKING

from bt_probe.cli import common
from bt_probe.errors import RunError
from bt_probe.robot.backend import Capability

if TYPE_CHECKING:
    from bt_probe.dxl.physics_link import PhysicsJoints
    from bt_probe.model.robot_description import RobotDescription

#: What a backend needs to be the emulator's physics.
PHYSICS = (Capability.GROUND_TRUTH, Capability.LIMP_JOINTS)


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.description = (
        "Emulate a robot's MX-106(2.0) servos (Protocol 2.0) on a pseudo-terminal; the first "
        "line of stdout is the pty to give `bt-probe run --backend servo --port`."
    )
    ap.add_argument("--robot", default="hexapod", help="shipped robot name or description file")
    ap.add_argument("--baud", type=int, default=1_000_000, help="bus baud rate (for timing)")
    ap.add_argument(
        "--wire-timing",
        action="store_true",
        help="delay answers by Return Delay Time and pace them to the baud rate",
    )
    ap.add_argument(
        "--fault", action="append", default=[], metavar="SPEC", help="e.g. id=12:silent@t=3"
    )
    ap.add_argument("--load", type=float, default=0.0, help="load current (mA) on every servo")
    ap.add_argument("--seed", type=int, default=0, help="seed of the fault dice (and the sim)")
    phys = ap.add_argument_group(
        "physics mode",
        "the joints are a simulated robot's; one control period per goal-position sync write",
    )
    phys.add_argument(
        "--physics",
        dest="backend",
        metavar="NAME",
        help="simulate the robot's joints on this backend (one with ground truth and limp "
        "joints, e.g. pybullet)",
    )
    phys.add_argument("--testbed", help="shipped testbed name or file (default experiment-a)")
    phys.add_argument("--gait", choices=("forward", "backward"), help="walk direction (start)")
    phys.add_argument("--stance", choices=("symmetric", "asymmetric"), help="start stance")
    phys.add_argument(
        "--start-offset",
        nargs=2,
        type=float,
        default=(0.0, 0.0),
        metavar=("DX", "DY"),
        help="shift of the start pose (m), as the walk's",
    )
    phys.add_argument("--truth-out", metavar="FILE", help="ground truth JSON, written on exit")
    ap.add_argument(
        "--exit-on-close",
        action="store_true",
        help="end when the client that talked to the bus closes the pty",
    )
    common.add_backend_arguments(ap, PHYSICS, flag=None)


def main(args: argparse.Namespace) -> int:
    from bt_probe.dxl.emulator import Fault, FaultSpecError, PtyPort, ServoBus
    from bt_probe.model.robot_description import load_robot

    try:
        faults = [Fault.parse(s) for s in args.fault]
    except FaultSpecError as exc:
        raise RunError(str(exc)) from None
    robot = load_robot(args.robot)
    if args.baud <= 0:
        raise RunError(f"--baud must be positive, got {args.baud}")
    options = common.backend_options(args)
    physics_only = {
        "--testbed": args.testbed is not None,
        "--gait": args.gait is not None,
        "--stance": args.stance is not None,
        "--start-offset": tuple(args.start_offset) != (0.0, 0.0),
        "--truth-out": args.truth_out is not None,
    }
    if args.backend is None:
        given = [k for k, v in physics_only.items() if v]
        if given:
            raise RunError(f"{', '.join(given)} needs --physics")
    elif args.load:
        raise RunError(
            "--load has no meaning with --physics (current comes from the simulation; "
            "--fault load=MA overrides it)"
        )
    joints = None
    if args.backend is not None:
        joints = _physics_joints(robot, args, options)
        bus = ServoBus(
            joints.initial_positions(),
            faults=faults,
            baud=args.baud,
            wire_timing=args.wire_timing,
            seed=args.seed,
            joints=joints,
        )
    else:
        bus = ServoBus.from_robot(
            robot,
            faults=faults,
            baud=args.baud,
            wire_timing=args.wire_timing,
            load_ma=args.load,
            seed=args.seed,
        )
    stop = {"flag": False}

    def _on_signal(signum: int, frame: object) -> None:
        stop["flag"] = True

    signal.signal(signal.SIGINT, _on_signal)
    signal.signal(signal.SIGTERM, _on_signal)
    try:
        with PtyPort() as port:
            print(port.path, flush=True)
            if args.exit_on_close:
                port.release_slave()
            bus.serve(port, lambda: stop["flag"], stop_on_hangup=args.exit_on_close)
    finally:
        if joints is not None:
            joints.close()
            if args.truth_out:
                from bt_probe.files import atomic

                atomic.write_json(args.truth_out, joints.truth_record())
    return 0


def _physics_joints(
    robot: RobotDescription, args: argparse.Namespace, options: dict[str, object]
) -> PhysicsJoints:
    """The simulated robot for physics mode, standing where the walk will start."""
    from bt_probe.dxl.physics_link import PhysicsJoints
    from bt_probe.model.testbed import load_testbed
    from bt_probe.robot import backend_table
    from bt_probe.walk.gait import start_pose

    entry = backend_table.require(args.backend, *PHYSICS, purpose="the emulator's physics")
    testbed = load_testbed(args.testbed or "experiment-a")
    start = start_pose(robot, testbed, args.gait, args.stance, tuple(args.start_offset))
    backend = entry.create(testbed, args.seed, options)
    return PhysicsJoints(robot, backend, start)  # type: ignore[arg-type]
