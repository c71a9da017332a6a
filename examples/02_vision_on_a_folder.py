"""Example 2: the vision program alone on recorded stereo frames (or two webcams), as on the real station.

With ``--images DIR`` (``DIR/left/*.png``, ``DIR/right/*.png``) and ``--calibration FILE`` (OpenCV YAML or
Bouguet .mat) it runs the chosen preset over your frames; ``--webcams 0 1`` reads two cameras instead.
Without them it first renders a few frames of the twin's station into a temporary folder (that part uses
MuJoCo; the vision part does not).

    uv run python examples/02_vision_on_a_folder.py [--images DIR --calibration FILE] [--preset thesis]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from vision.calibration import load_stereo
from vision.pipeline import VisualServoing
from vision.presets import PRESETS, at_width
from vision.sources import FolderSource, WebcamSource


def render_demo_frames(folder: Path, pairs: int = 16, width: int = 640) -> Path:
    """A few pairs of the thesis-demo operator, left at t and right 71 ms later, and the rig's truth."""
    import cv2

    from twin.station.config import CAMERA_NAMES, SceneConfig
    from twin.station.operator import Operator, OperatorSettings
    from twin.world.cameras import C270Rig
    from twin.world.scene import Scene
    from vision.calibration import save_yaml

    cfg = SceneConfig(optics=SceneConfig().optics.at_width(width))
    scene = Scene.build(cfg)
    op = Operator(OperatorSettings("thesis-demo"), seed=0)
    for side in ("left", "right"):
        (folder / side).mkdir(parents=True, exist_ok=True)
    with C270Rig(scene) as rig:
        for k in range(pairs):
            t = 1.5 + 0.5 * k  # the operator brings the target to the initial point, holds it, moves on
            for side, cam, dt in (("left", CAMERA_NAMES[0], 0.0), ("right", CAMERA_NAMES[1], 0.071)):
                scene.set_target(op.p_m(t + dt))
                cv2.imwrite(str(folder / side / f"{k:03d}.png"), rig.image(cam, t + dt))
        save_yaml(folder / "stereo.yaml", rig.true_rig("mm"), (cfg.optics.width_px, cfg.optics.height_px))
    return folder / "stereo.yaml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--images", default=None, help="folder with left/ and right/ image pairs")
    ap.add_argument("--webcams", nargs=2, default=None, metavar=("LEFT", "RIGHT"), help="two webcams instead")
    ap.add_argument("--calibration", default=None, help="stereo calibration (.yaml or .mat)")
    ap.add_argument("--preset", default="thesis", choices=sorted(PRESETS), help="vision preset (default thesis)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if args.webcams:
            source = WebcamSource(*args.webcams)
        else:
            folder = Path(args.images) if args.images else Path(tmp)
            if not args.images:
                args.calibration = str(render_demo_frames(folder))
            source = FolderSource(folder)
        if not args.calibration:
            ap.error("--calibration is needed with your own frames")
        rig = load_stereo(args.calibration)
        vs = None
        for k, pair in enumerate(source):
            if vs is None:
                vs = VisualServoing(rig, at_width(PRESETS[args.preset], pair.left.shape[1]))
            d = vs.step(pair.left, pair.right, t=0.3 * k)
            raw = "" if d.raw_mm is None else " at " + " ".join(f"{v:7.1f}" for v in d.raw_mm) + " mm"
            sent = "" if d.send is None else "  send " + ":".join(f"{v:.1f}" for v in d.send)
            print(f"{pair.name or k:>8}  {d.state.value:<18}{raw}{sent}")
        source.close()


if __name__ == "__main__":
    main()
