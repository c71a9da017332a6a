"""Twin room (cli): `twin calibrate` — the thesis's stereo calibration on rendered board views or a user's pairs."""

from __future__ import annotations

from pathlib import Path

from twin.cli.common import SEED, add_scene_options, num, parse_board, scene_config_from_args


def add_parser(sub) -> None:
    p = sub.add_parser("calibrate", help="stereo calibration like the thesis's (Bouguet's toolbox) on rendered "
                       "images of the 1 x 1 m board, or on your own image pairs")
    p.add_argument("--out", default="out/calibration", help="output folder (default out/calibration)")
    p.add_argument("--views", type=num(3, 1000, int), default=30, help="board poses to render (default 30, as the thesis)")
    p.add_argument("--seed", type=SEED, default=0, help="seed of the board poses (default 0)")
    p.add_argument("--model", choices=("k1k2", "k1k2p", "full", "thesis"), default="thesis",
                   help="distortion model (default thesis: k1 k2 p1 p2 k3 and the skew estimated, the 3 views with the "
                   "highest error dropped; k1k2p is Bouguet's default)")
    p.add_argument("--renderer", choices=("mujoco", "pyrender"), default="mujoco", help="renderer (default mujoco)")
    p.add_argument("--images", default=None, help="calibrate your own pairs from DIR/left and DIR/right instead")
    p.add_argument("--board", type=parse_board, default=(9, 9),
                   help="inner corners COLSxROWS, or auto to try the common sizes (default 9x9)")
    p.add_argument("--strict", action="store_true", help="with --images: refuse a folder with an unreadable file or a "
                   "pair without the board, instead of skipping it")
    p.add_argument("--min-pairs", type=num(3, 10000, int), default=6, help="with --images: the fewest usable pairs (default 6)")
    p.add_argument("--square", type=num(0, 10000, lo_open=True), default=100.0, help="square size in mm (default 100)")
    add_scene_options(p)
    p.set_defaults(func=run)


def run(args) -> int:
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
