"""Twin room (cli): `twin scene` and `twin calibrate` — the station and its cameras."""

from __future__ import annotations
import math
from pathlib import Path
import numpy as np
from twin.cli.common import scene_config_from_args


def cmd_scene(args) -> int:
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


def cmd_calibrate(args) -> int:
    from twin.studies.calibration import calibrate_rendered
    from vision.calibrate import calibrate_pairs, detect_board_size, read_pairs, write_outputs

    out = Path(args.out)
    skipped = []
    if args.images:
        names, pairs, skipped = read_pairs(args.images, strict=args.strict)
        if len(pairs) < max(3, args.min_pairs):
            from vision.calibrate import CalibrationFailed

            raise CalibrationFailed(f"{args.images}: {len(pairs)} readable pair(s), at least {max(3, args.min_pairs)} "
                                    "are needed")
        board = args.board
        if board == "auto":
            board = detect_board_size([p[0] for p in pairs])
            print(f"  board          {board[0]}x{board[1]} inner corners found (--board auto)")
        size = (pairs[0][0].shape[1], pairs[0][0].shape[0])
        result = calibrate_pairs(pairs, board, args.square, size, args.model, progress=True, names=names,
                                 min_pairs=args.min_pairs, strict=args.strict)
        result.view_reports = skipped + result.view_reports
        truth = None
    else:
        cfg = scene_config_from_args(args)
        result, truth = calibrate_rendered(cfg, views=args.views, seed=args.seed, model=args.model,
                                           renderer=args.renderer, progress=True)
    report = write_outputs(out, result, truth)
    print(f"calibration written to {out}/ (stereo.yaml, Calib_Results_stereo.mat, residuals.png, report.json)")
    given = len(result.view_reports) if args.images else report["views"]
    print(f"  views used     {report['views']} of {given} pair(s)")
    for rep in result.view_reports:
        if not rep["used"]:
            print(f"    skipped      {rep['name']}: {rep['reason']}")
    detectors = [rep.get("detector_left", "") + "/" + rep.get("detector_right", "") for rep in result.view_reports
                 if rep["used"]]
    if any("classic" in d for d in detectors):
        print(f"  detector       {sum('classic' in d for d in detectors)} view(s) found by the classic detector "
              "(findChessboardCorners + cornerSubPix), the rest by findChessboardCornersSB")
    s = report["std"]
    print(f"  std deviation  fc left {s['fc_left'][0]:.2f}/{s['fc_left'][1]:.2f} px, cc left "
          f"{s['cc_left'][0]:.2f}/{s['cc_left'][1]:.2f} px; T {' / '.join(f'{v:.3f}' for v in s['T'])} mm; "
          f"om {' / '.join(f'{v * 1e3:.3f}' for v in s['om'])} mrad")
    for w in report["warnings"]:
        print(f"  warning        {w}")
    print(f"  RMS            left {report['rms_left_px']:.3f} px, right {report['rms_right_px']:.3f} px, "
          f"stereo {report['rms_stereo_px']:.3f} px")
    print(f"  baseline       {report['baseline_mm']:.3f} mm")
    if truth is not None:
        e = report["errors_vs_truth"]
        print("  error against the ground truth:")
        print(f"      focal length   left {e['fc_left_rel'] * 100:.3f} %, right {e['fc_right_rel'] * 100:.3f} %")
        print(f"      principal pt   left {e['cc_left_px']:.2f} px, right {e['cc_right_px']:.2f} px")
        print(f"      distortion     left {e['kc_left_abs']:.4f}, right {e['kc_right_abs']:.4f} (max |dk|)")
        print(f"      baseline       {e['baseline_mm']:.3f} mm; T {e['T_mm']:.3f} mm; rotation {e['rotation_deg']:.4f} deg")
    return 0
