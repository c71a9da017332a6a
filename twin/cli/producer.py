"""Twin room: the producer on the wall clock (`twin producer --dir D`) — the counterpart of `twin consumer`.

The thesis's MATLAB loop with rendered cameras: the operator moves the target in real time, the left
image is taken at t and the right one 71 ms later, the vision pipeline decides, and the frame goes
through the real files of directory D to whatever consumer is there (the emulated IRC5 or a real one).
"""

from __future__ import annotations

import logging
from dataclasses import replace
from pathlib import Path

from controller.transport.files import LinkNames, Producer, WallClock
from twin.world.cameras import C270Rig
from twin.station.lens import LensModel
from twin.station.config import CAMERA_NAMES
from twin.world.scene import Scene

log = logging.getLogger(__name__)


def run_producer(args) -> int:
    from twin.experiment.loop import _vision_settings
    from twin.station.operator import Operator
    from twin.experiment.scenario import scenario
    from vision.pipeline import VisualServoing

    sc = scenario(args.scenario)
    if args.width:
        sc = sc.with_(scene=replace(sc.scene, optics=sc.scene.optics.at_width(args.width)))
    seconds = args.seconds if args.seconds is not None else sc.duration_s
    scene = Scene.build(sc.scene)
    lenses = {n: LensModel.webcam(n) if sc.cameras.lens == "webcam" else LensModel.ideal() for n in CAMERA_NAMES}
    clock = WallClock()
    operator = Operator(sc.operator, sc.seed)
    sent = 0
    with C270Rig(scene, lenses=lenses, settings=sc.cameras.capture, renderer=sc.cameras.renderer) as cams:
        vs = VisualServoing(cams.true_rig("mm"), _vision_settings(sc))
        producer = Producer(Path(args.dir), names=LinkNames(buffer=args.buffer), clock=clock,
                            poll_s=sc.timing.producer_poll_s, timeout_s=None)
        t0 = clock.now()
        print(f"producer on {args.dir}: scenario {sc.name}, {seconds:g} s; waiting for {producer.names.semaphore_b} "
              "from the consumer", flush=True)
        while (t := clock.now() - t0) < seconds:
            scene.set_target(operator.p_m(t))
            left = cams.image(CAMERA_NAMES[0], t)
            clock.sleep(max(0.0, t + sc.cameras.capture.skew_s - (clock.now() - t0)))
            t1 = clock.now() - t0
            scene.set_target(operator.p_m(t1))
            right = cams.image(CAMERA_NAMES[1], t1)
            decision = vs.step(left, right)
            if decision.send is not None:
                producer.send(decision.send)
                sent += 1
            log.info("t=%.2f %s %s", t, decision.state.value, decision.send)
    print(f"{sent} frame(s) sent")
    return 0
