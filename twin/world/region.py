"""Twin room: exact region rendering — a camera's image re-rendered only where something moved.

In the thesis's station nothing but the target (and the operator's hand) moves in the cameras' view, so a
frame differs from the one before only inside the image of what moved. `RegionCache` keeps, per camera, the
last ideal (pinhole) grayscale image and the last distorted one; per frame it

1. projects the bounding sphere of every geom that can move (a geom of a body with a joint, a free joint or
   a mocap body) into the ideal image — the eight corners of the sphere's camera-aligned bounding cube, so
   the box contains the geom's whole image — and takes the union of these boxes now and at the last frame
   (what appears and what disappears), plus a margin;
2. renders only that window (`WindowRenderer`: the full frame's projection, its viewport moved so that the
   window lands on a small buffer; an off-axis camera with a moved principal point gives other rounding and
   flips edge pixels), and pastes it into the cached ideal image;
3. re-applies the inverse distortion map only on the tiles of the distorted image whose sources touch the
   window (each 16 x 16 tile's source box is precomputed), reading the full cached ideal image, so every
   remapped pixel is the one the full frame would give.

A full frame is rendered instead (and counted) for the first frame, when a moving geom comes near the
camera's plane (its box is not bounded), and when the window would cover more than `FULL_ABOVE` of the
frame (then the full render is as cheap). ``tests/twin/test_region.py`` checks it against the full render.
"""

from __future__ import annotations

import math

import cv2
import mujoco
import numpy as np

from twin.station.config import CV_TO_MUJOCO_CAMERA  # noqa: F401 - the frames' convention, documented there

#: Pixels added around the projected box (rasterisation covers a pixel whose centre is inside a triangle).
MARGIN_PX = 3
#: Window sizes are rounded up to a multiple of this.
QUANTUM_PX = 16
#: A window larger than this fraction of the frame, or than the window buffer, is rendered as the full frame.
FULL_ABOVE = 0.35
WINDOW_MAX_PX = 640
TILE_PX = 16
NEAR_M = 0.02


def moving_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Geoms whose pose can change during a run: those of bodies with a joint (or below one) or mocap."""
    moving_body = np.zeros(model.nbody, bool)
    for b in range(1, model.nbody):
        parent = model.body_parentid[b]
        moving_body[b] = model.body_jntnum[b] > 0 or model.body_mocapid[b] >= 0 or moving_body[parent]
    return np.array([g for g in range(model.ngeom) if moving_body[model.geom_bodyid[g]]], dtype=np.int64)


class WindowRenderer:
    """A small offscreen buffer (``bw`` x ``bh``) for one camera, into which any window of the full frame is
    rendered with the full frame's projection: the viewport is the full frame moved so that the window lands
    on the buffer, and only the buffer's pixels are rasterised. The projection is the full frame's, so the
    window's pixels are the full render's (tested; at most one grey level apart where shading is
    interpolated)."""

    def __init__(self, model: mujoco.MjModel, camera_id: int, bw: int, bh: int):
        from mujoco import gl_context

        m = model
        keep = (m.vis.global_.offwidth, m.vis.global_.offheight)
        m.vis.global_.offwidth, m.vis.global_.offheight = bw, bh  # the buffer's size is read at context creation
        try:
            self._gl = gl_context.GLContext(bw, bh)
            self._gl.make_current()
            self._ctx = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_150.value)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._ctx)
        finally:
            m.vis.global_.offwidth, m.vis.global_.offheight = keep
        self.model, self.cid, self.bw, self.bh = m, camera_id, bw, bh
        self._scene = mujoco.MjvScene(m, maxgeom=10000)
        self._opt = mujoco.MjvOption()
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = camera_id

    def render(self, data: mujoco.MjData, sw: int, sh: int, f_px: float, x0: int, y0: int, w: int, h: int) -> np.ndarray:
        """The RGB window (x0, y0, w, h) of the full sw x sh frame (focal length f_px, centred)."""
        m, cid = self.model, self.cid
        m.cam_resolution[cid] = (sw, sh)
        m.cam_sensorsize[cid] = (float(sw), float(sh))
        m.cam_intrinsic[cid] = (f_px, f_px, 0.0, 0.0)
        self._gl.make_current()
        mujoco.mjv_updateScene(m, data, self._opt, None, self._cam, mujoco.mjtCatBit.mjCAT_ALL.value, self._scene)
        # OpenGL counts rows from the bottom: the window's rows y0..y0+h-1 are the frame's sh-y0-h..sh-y0-1
        mujoco.mjr_render(mujoco.MjrRect(-x0, -(sh - y0 - h), sw, sh), self._scene, self._ctx)
        out = np.empty((h, w, 3), np.uint8)
        mujoco.mjr_readPixels(out, None, mujoco.MjrRect(0, 0, w, h), self._ctx)
        return out[::-1]

    def close(self) -> None:
        if self._gl is not None:
            self._ctx.free()
            self._gl.free()
            self._gl = None


class RegionCache:
    """The region renderer of one camera (see the module docstring); `image` gives the distorted gray."""

    def __init__(self, backend, scene, camera: str, src_size: tuple[int, int], f_px: float, maps, mx=None, my=None,
                 out_size: tuple[int, int] | None = None):
        self.backend, self.scene, self.camera = backend, scene, camera
        self.sw, self.sh = src_size
        self.f = float(f_px)
        self.maps = maps  # the camera's fixed-point remap maps (None: no distortion)
        self.out_w, self.out_h = out_size or src_size
        self.cid = scene.model.camera(camera).id
        self.geoms = moving_geoms(scene.model)
        self._ideal: np.ndarray | None = None
        self._out: np.ndarray | None = None
        self._last_box: tuple[int, int, int, int] | None = None
        self.counts = {"region": 0, "full": 0, "fallback": 0}
        self._tiles = None if maps is None else _tile_sources(mx, my, TILE_PX)
        self._win: WindowRenderer | None = None

    # ------------------------------------------------------------------ geometry
    def _box_now(self) -> tuple[int, int, int, int] | None | str:
        """The ideal-image box (x0, y0, x1, y1) holding every moving geom's image, "none" when none is in
        front of the camera, or None when a geom is too close to the camera's plane to bound."""
        m, d = self.scene.model, self.scene.data
        if len(self.geoms) == 0:
            return "none"
        c = d.cam_xpos[self.cid]
        R = d.cam_xmat[self.cid].reshape(3, 3)
        p = (d.geom_xpos[self.geoms] - c) @ R  # camera frame: x right, y up, looking along -z
        r = m.geom_rbound[self.geoms]
        depth = -p[:, 2]
        front = depth + r > NEAR_M
        if not np.any(front):
            return "none"
        p, r, depth = p[front], r[front], depth[front]
        if np.any(depth - r <= NEAR_M):
            return None
        # the bounding cube's corners: x and y extremes at the nearest depth give the widest projection
        zn = depth - r
        xs = np.concatenate([(p[:, 0] - r) / zn, (p[:, 0] + r) / zn, (p[:, 0] - r) / (depth + r),
                             (p[:, 0] + r) / (depth + r)])
        ys = np.concatenate([(p[:, 1] - r) / zn, (p[:, 1] + r) / zn, (p[:, 1] - r) / (depth + r),
                             (p[:, 1] + r) / (depth + r)])
        u = self.f * xs + self.sw / 2.0
        v = -self.f * ys + self.sh / 2.0
        x0, x1 = int(math.floor(u.min())) - MARGIN_PX, int(math.ceil(u.max())) + MARGIN_PX
        y0, y1 = int(math.floor(v.min())) - MARGIN_PX, int(math.ceil(v.max())) + MARGIN_PX
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, self.sw), min(y1, self.sh)
        if x0 >= x1 or y0 >= y1:
            return "none"
        return x0, y0, x1, y1

    def _window(self, box):
        """The box grown to a quantised size, kept inside the image."""
        x0, y0, x1, y1 = box
        w = min(self.sw, QUANTUM_PX * math.ceil((x1 - x0) / QUANTUM_PX))
        h = min(self.sh, QUANTUM_PX * math.ceil((y1 - y0) / QUANTUM_PX))
        x0 = min(x0, self.sw - w)
        y0 = min(y0, self.sh - h)
        return x0, y0, w, h

    # ------------------------------------------------------------------ rendering
    def _render_full(self) -> None:
        rgb = self.backend.rgb(self.camera, self.sw, self.sh, self.f)
        self._ideal = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        self._out = self._ideal if self.maps is None else cv2.remap(
            self._ideal, self.maps[0], self.maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)

    def _render_window(self, x0: int, y0: int, w: int, h: int) -> None:
        if self._win is None:
            self._win = WindowRenderer(self.scene.model, self.cid, min(WINDOW_MAX_PX, self.sw), min(WINDOW_MAX_PX, self.sh))
        rgb = self._win.render(self.scene.data, self.sw, self.sh, self.f, x0, y0, w, h)
        self._ideal[y0:y0 + h, x0:x0 + w] = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        if self.maps is None:
            return
        tx0, ty0, tx1, ty1 = self._tiles
        hit = (tx0 < x0 + w) & (tx1 >= x0) & (ty0 < y0 + h) & (ty1 >= y0)  # sources touch the window
        rows, cols = np.nonzero(hit)
        if len(rows) == 0:
            return
        v0, v1 = rows.min() * TILE_PX, min((rows.max() + 1) * TILE_PX, self.out_h)
        u0, u1 = cols.min() * TILE_PX, min((cols.max() + 1) * TILE_PX, self.out_w)
        self._out[v0:v1, u0:u1] = cv2.remap(self._ideal, self.maps[0][v0:v1, u0:u1], self.maps[1][v0:v1, u0:u1],
                                            cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)

    def image(self) -> np.ndarray:
        """The distorted grayscale image at the scene's current state (uint8; a view of the cache: copy it to
        keep it past the next call)."""
        box = self._box_now()
        if self._ideal is None or box is None:
            self.counts["fallback"] += 1
            self._render_full()
            self._last_box = box if isinstance(box, tuple) else None
            return self._out
        if box == "none" and self._last_box is None:
            self.counts["region"] += 1  # nothing moving in view, now or before: the cached frame is the frame
            return self._out
        boxes = [b for b in (box, self._last_box) if isinstance(b, tuple)]
        union = (min(b[0] for b in boxes), min(b[1] for b in boxes), max(b[2] for b in boxes), max(b[3] for b in boxes))
        x0, y0, w, h = self._window(union)
        if w * h > FULL_ABOVE * self.sw * self.sh or w > WINDOW_MAX_PX or h > WINDOW_MAX_PX:
            self.counts["full"] += 1
            self._render_full()
        else:
            self.counts["region"] += 1
            self._render_window(x0, y0, w, h)
        self._last_box = box if isinstance(box, tuple) else None
        return self._out

    def close(self) -> None:
        if self._win is not None:
            self._win.close()
            self._win = None

    def invalidate(self) -> None:
        """Something static changed (the scene, the lighting, the intrinsics): the next frame is full."""
        self._ideal = None
        self._last_box = None


def _tile_sources(mx: np.ndarray, my: np.ndarray, tile: int):
    """Per tile of the distorted image, the box of ideal pixels its bilinear samples read (x0, y0, x1, y1
    inclusive, as four arrays of tiles)."""
    H, W = mx.shape
    th, tw = math.ceil(H / tile), math.ceil(W / tile)
    pad = lambda a, fill: np.pad(a, ((0, th * tile - H), (0, tw * tile - W)), constant_values=fill)  # noqa: E731
    fx, fy = np.floor(mx), np.floor(my)
    lo_x = pad(fx, np.inf).reshape(th, tile, tw, tile).min(axis=(1, 3))
    hi_x = pad(fx + 1, -np.inf).reshape(th, tile, tw, tile).max(axis=(1, 3))
    lo_y = pad(fy, np.inf).reshape(th, tile, tw, tile).min(axis=(1, 3))
    hi_y = pad(fy + 1, -np.inf).reshape(th, tile, tw, tile).max(axis=(1, 3))
    return lo_x, lo_y, hi_x, hi_y
