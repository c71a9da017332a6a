"""Twin room (cli): `twin scene` — the world built, scene.xml and the two camera images written, a summary."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from twin.cli.common import add_scene_options, scene_config_from_args


def add_parser(sub) -> None:
    p = sub.add_parser("scene", help="build the world, write scene.xml and the two camera images, print a summary")
    p.add_argument("--out", default="out/scene", help="output folder (default out/scene)")
    p.add_argument("--renderer", choices=("mujoco", "pyrender"), default="mujoco", help="renderer (default mujoco)")
    p.add_argument("--ideal-lens", action="store_true", help="no distortion (default: the webcam-like barrel)")
    add_scene_options(p)
    p.set_defaults(func=run)


def run(args) -> int:
    import cv2

    from twin.world.cameras import C270Rig
    from twin.station.lens import LensModel
    from twin.station.config import CAMERA_NAMES
    from twin.world.scene import Scene

    cfg = scene_config_from_args(args)
    scene = Scene.build(cfg)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "scene.xml").write_text(scene.to_xml())
    threshold = 0.6 * 255
    rows = []
    lenses = {n: LensModel.ideal() if args.ideal_lens else LensModel.webcam(n) for n in CAMERA_NAMES}
    with C270Rig(scene, lenses=lenses, renderer=args.renderer) as rig:
        cv2.imwrite(str(out / "left.png"), rig.image(CAMERA_NAMES[0], 0.0))
        cv2.imwrite(str(out / "right.png"), rig.image(CAMERA_NAMES[1], 0.0))
        start = np.array(cfg.target_start_mm) / 1000.0
        for depth in (1.1, 1.5, 2.0):
            scene.set_target(np.array([0.0, 0.0, depth]))
            area = int(np.count_nonzero(rig.image(CAMERA_NAMES[0], 0.0) > threshold))
            r_px = cfg.optics.f_px * cfg.target_diameter_mm / 2000.0 / depth
            rows.append((depth, area, math.pi * r_px * r_px))
        scene.set_target(start)
        lens = rig.left.bouguet
    o = cfg.optics
    print(f"scene written to {out}/ (scene.xml, left.png, right.png)")
    print(f"  images        {o.width_px} x {o.height_px} px, {o.fov_deg:g} deg field of view read as {o.fov_reading}")
    print(f"  intrinsics    fx = fy = {o.f_px:.2f} px, cc = ({o.cc_px[0]:.1f}, {o.cc_px[1]:.1f}) px, "
          f"pixel pitch {o.pixel_pitch_mm * 1000:.3f} um at {o.focal_mm:g} mm")
    print(f"  left lens     kc = {[round(k, 5) for k in lens.kc]}, cc = ({lens.cc[0]:.1f}, {lens.cc[1]:.1f}) px "
          f"({'ideal' if args.ideal_lens else 'webcam-like barrel'}); renderer {args.renderer}")
    print(f"  baseline      {cfg.baseline_mm:g} mm, toe-in {cfg.toe_in_deg:g} deg")
    print(f"  arc height    {cfg.arc_height_mm:g} mm; station offset {tuple(cfg.station_offset_mm)} mm")
    print(f"  target        {cfg.target_diameter_mm:g} mm ball at {tuple(cfg.target_start_mm)} mm (left camera)")
    print("  target area on the optical axis (pixels above 60 % grey, left C270 image; thesis needs > 4000):")
    print("      depth m    rendered px    predicted px")
    for depth, area, predicted in rows:
        print(f"      {depth:7.2f}    {area:11d}    {predicted:12.0f}")
    return 0
