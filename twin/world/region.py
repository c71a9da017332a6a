"""Twin room: region rendering — a camera's image re-rendered only where something moved, equal to the full
render but for rare pixels on a moving geom's edge (step 2).

In the thesis's station nothing but the target (and the operator's hand) moves in the cameras' view, so a
frame differs from the one before only inside the image of what moved. `RegionCache` keeps, per camera, the
last ideal (pinhole) grayscale image and the last distorted one; per frame it

1. projects spheres that hold every geom that can move (a geom of a body with a joint, or a mocap body:
   `_bounding_spheres`) into the ideal image — the corners of each sphere's camera-aligned bounding cube, so
   the box contains the geom's whole image — and takes the union of these boxes now and at the last frame
   (what appears and what disappears), plus a margin;
2. renders only that window (`WindowRenderer`: the full frame's projection, its viewport moved so that the
   window lands on a small buffer, aligned to the frame's pixel grid; an off-axis camera with a moved
   principal point gives other rounding and flips more edge pixels), and pastes it into the cached ideal
   image. The window's translation is applied by the rasteriser in floating point, so now and then one pixel
   on a moving geom's edge is covered in one render and not in the other (measured: a few pixels in a
   thousand frames; `tests/twin/test_region.py` bounds them);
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

#: Pixels added around the projected box (rasterisation covers a pixel whose centre is inside a triangle).
MARGIN_PX = 3
#: Window sizes are rounded up to a multiple of this.
QUANTUM_PX = 16
#: A window larger than this fraction of the frame, or than the window buffer, is rendered as the full frame.
FULL_ABOVE = 0.35
WINDOW_MAX_PX = 640
#: The window keeps the frame's pixel grid modulo this many pixels (see `WindowRenderer.render`).
ALIGN_PX = 16
#: The window buffer's sides are multiples of this (fewer resizes).
BUFFER_STEP_PX = 32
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
    """A small offscreen buffer (``bw`` x ``bh``) into which any window of a camera's full frame is rendered
    with the full frame's projection: the viewport is the full frame moved so that the window lands on the
    buffer, and only the buffer's pixels are rasterised. The projection is the full frame's, so the window's
    pixels are the full render's (tested; at most one grey level apart where shading is interpolated). The
    software rasteriser shades every pixel of the buffer, so its cost grows with the buffer's area: `fit`
    resizes it to the window (measured on this 2-core machine: a 128 px window costs 0.9 ms in a 144 px
    buffer, 4.8 ms in a 656 px one; a resize costs 0.05-2 ms, a new context 70 ms). One renderer serves both
    cameras of a rig."""

    def __init__(self, model: mujoco.MjModel, bw: int, bh: int):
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
        self.model, self.bw, self.bh = m, bw, bh
        self.resizes = 0
        self._scene = mujoco.MjvScene(m, maxgeom=10000)
        self._opt = mujoco.MjvOption()
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED

    def fit(self, w: int, h: int) -> "WindowRenderer":
        """Resize the buffer, when needed, to hold a w x h window (plus the alignment, rounded up to
        `BUFFER_STEP_PX`); a buffer more than twice the area it needs is shrunk."""
        bw = BUFFER_STEP_PX * math.ceil((w + ALIGN_PX) / BUFFER_STEP_PX)
        bh = BUFFER_STEP_PX * math.ceil((h + ALIGN_PX) / BUFFER_STEP_PX)
        if bw > self.bw or bh > self.bh or self.bw * self.bh > 2 * bw * bh:
            self._gl.make_current()
            mujoco.mjr_resizeOffscreen(bw, bh, self._ctx)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._ctx)
            self.bw, self.bh = bw, bh
            self.resizes += 1
        return self

    def render(self, data: mujoco.MjData, cid: int, sw: int, sh: int, f_px: float, x0: int, y0: int, w: int,
               h: int) -> np.ndarray:
        """The RGB window (x0, y0, w, h) of camera ``cid``'s full sw x sh frame (focal length f_px, centred)."""
        m = self.model
        m.cam_resolution[cid] = (sw, sh)
        m.cam_sensorsize[cid] = (float(sw), float(sh))
        m.cam_intrinsic[cid] = (f_px, f_px, 0.0, 0.0)
        self._cam.fixedcamid = cid
        self._gl.make_current()
        mujoco.mjv_updateScene(m, data, self._opt, None, self._cam, mujoco.mjtCatBit.mjCAT_ALL.value, self._scene)
        # OpenGL counts rows from the bottom: the window's rows y0..y0+h-1 are the frame's sh-y0-h..sh-y0-1. The
        # window lands at (ax, ay) in the buffer so that every pixel keeps its column and row modulo ALIGN_PX:
        # the rasteriser shades in 2 x 2 quads and tiles, and texture lookups take derivatives within a quad
        b = sh - y0 - h
        ax, ay = x0 % ALIGN_PX, b % ALIGN_PX
        viewport, window = mujoco.MjrRect(ax - x0, ay - b, sw, sh), mujoco.MjrRect(ax, ay, w, h)
        mujoco.mjr_render(viewport, self._scene, self._ctx)
        out = np.empty((h, w, 3), np.uint8)
        mujoco.mjr_readPixels(out, None, window, self._ctx)
        return out[::-1]

    def close(self) -> None:
        if self._gl is not None:
            self._ctx.free()
            self._gl.free()
            self._gl = None


class RegionCache:
    """The region renderer of one camera (see the module docstring); `image` gives the distorted gray."""

    def __init__(self, backend, scene, camera: str, src_size: tuple[int, int], f_px: float, maps, mx=None, my=None,
                 out_size: tuple[int, int] | None = None, window: WindowRenderer | None = None):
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
        #: what the last `image` changed in the distorted image: (u0, v0, u1, v1), () for nothing, None for all
        self.changed: tuple[int, int, int, int] | tuple[()] | None = None
        self._tiles = None if maps is None else _tile_sources(mx, my, TILE_PX)
        self._own_window = window is None
        self._window_renderer = window
    # ------------------------------------------------------------------ geometry
    def _box_now(self) -> tuple[int, int, int, int] | None | str:
        """The ideal-image box (x0, y0, x1, y1) holding every moving geom's image, "none" when none is in
        front of the camera, or None when a geom is too close to the camera's plane to bound."""
        m, d = self.scene.model, self.scene.data
        if len(self.geoms) == 0:
            return "none"
        c = d.cam_xpos[self.cid]
        R = d.cam_xmat[self.cid].reshape(3, 3)
        centres, r, owner = _bounding_spheres(m, d, self.geoms)
        p = (centres - c) @ R  # camera frame: x right, y up, looking along -z
        depth = -p[:, 2]
        if np.all(depth + r <= NEAR_M):
            return "none"
        if np.any((depth - r <= NEAR_M) & (depth + r > NEAR_M)):
            return None  # a sphere across the camera's plane: no bounded image
        front = depth - r > NEAR_M
        p, r, depth, owner = p[front], r[front], depth[front], owner[front]
        # each sphere's bounding cube: its x and y extremes at the nearest and farthest depth (4 per axis)
        zs = np.stack([depth - r, depth + r], axis=1)  # (n, 2)
        xs = np.concatenate([(p[:, 0:1] - r[:, None]) / zs, (p[:, 0:1] + r[:, None]) / zs], axis=1)
        ys = np.concatenate([(p[:, 1:2] - r[:, None]) / zs, (p[:, 1:2] + r[:, None]) / zs], axis=1)
        u0 = self.f * xs.min(axis=1) + self.sw / 2.0 - MARGIN_PX
        u1 = self.f * xs.max(axis=1) + self.sw / 2.0 + MARGIN_PX
        v0 = -self.f * ys.max(axis=1) + self.sh / 2.0 - MARGIN_PX
        v1 = -self.f * ys.min(axis=1) + self.sh / 2.0 + MARGIN_PX
        # one box per geom (the hull of its spheres); a geom whose box is wholly outside adds nothing
        n = int(owner.max()) + 1 if len(owner) else 0
        g0, g1 = np.full(n, np.inf), np.full(n, -np.inf)
        h0, h1 = np.full(n, np.inf), np.full(n, -np.inf)
        np.minimum.at(g0, owner, u0)
        np.maximum.at(g1, owner, u1)
        np.minimum.at(h0, owner, v0)
        np.maximum.at(h1, owner, v1)
        seen = (g1 > 0) & (g0 < self.sw) & (h1 > 0) & (h0 < self.sh)
        if not np.any(seen):
            return "none"
        x0, x1 = max(int(math.floor(g0[seen].min())), 0), min(int(math.ceil(g1[seen].max())), self.sw)
        y0, y1 = max(int(math.floor(h0[seen].min())), 0), min(int(math.ceil(h1[seen].max())), self.sh)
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
        if self._window_renderer is None:
            self._window_renderer = WindowRenderer(self.scene.model, w + ALIGN_PX, h + ALIGN_PX)
        rgb = self._window_renderer.fit(w, h).render(self.scene.data, self.cid, self.sw, self.sh, self.f, x0, y0, w, h)
        self._ideal[y0:y0 + h, x0:x0 + w] = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        if self.maps is None:
            self.changed = (x0, y0, x0 + w, y0 + h)
            return
        tx0, ty0, tx1, ty1 = self._tiles
        hit = (tx0 < x0 + w) & (tx1 >= x0) & (ty0 < y0 + h) & (ty1 >= y0)  # sources touch the window
        rows, cols = np.nonzero(hit)
        if len(rows) == 0:
            self.changed = ()
            return
        v0, v1 = rows.min() * TILE_PX, min((rows.max() + 1) * TILE_PX, self.out_h)
        u0, u1 = cols.min() * TILE_PX, min((cols.max() + 1) * TILE_PX, self.out_w)
        self.changed = (u0, v0, u1, v1)
        self._out[v0:v1, u0:u1] = cv2.remap(self._ideal, self.maps[0][v0:v1, u0:u1], self.maps[1][v0:v1, u0:u1],
                                            cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)

    def image(self) -> np.ndarray:
        """The distorted grayscale image at the scene's current state (uint8; a view of the cache: copy it to
        keep it past the next call)."""
        box = self._box_now()
        self.changed = None
        if self._ideal is None or box is None:
            self.counts["fallback"] += 1
            self._render_full()
            self._last_box = box if isinstance(box, tuple) else None
            return self._out
        if box == "none" and self._last_box is None:
            self.counts["region"] += 1  # nothing moving in view, now or before: the cached frame is the frame
            self.changed = ()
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
        if self._own_window and self._window_renderer is not None:
            self._window_renderer.close()
            self._window_renderer = None



def _bounding_spheres(m: mujoco.MjModel, d: mujoco.MjData, geoms: np.ndarray):
    """Spheres whose convex hull holds each geom, and the index (into ``geoms``) of the geom each belongs to: a
    sphere itself; a capsule or a cylinder, the spheres of its radius at both ends of its axis; a box, its
    eight corners; anything else, its bounding sphere (``geom_rbound``). The image of a geom is then inside
    the hull of its spheres' images (the projection of a convex hull is the hull of the projections)."""
    G = mujoco.mjtGeom
    idx = np.arange(len(geoms))
    types = m.geom_type[geoms]
    pos = d.geom_xpos[geoms]
    size = m.geom_size[geoms]
    centres, radii, owner = [], [], []
    line = np.isin(types, (G.mjGEOM_CAPSULE, G.mjGEOM_CYLINDER))
    box = types == G.mjGEOM_BOX
    other = ~(line | box)
    if np.any(other):
        centres.append(pos[other])
        radii.append(np.where(types[other] == G.mjGEOM_SPHERE, size[other, 0], m.geom_rbound[geoms[other]]))
        owner.append(idx[other])
    if np.any(line):
        axis = d.geom_xmat[geoms[line]].reshape(-1, 3, 3)[:, :, 2] * size[line, 1:2]
        for sign in (1.0, -1.0):
            centres.append(pos[line] + sign * axis)
            radii.append(size[line, 0])
            owner.append(idx[line])
    if np.any(box):
        rot = d.geom_xmat[geoms[box]].reshape(-1, 3, 3)
        for sx in (-1, 1):
            for sy in (-1, 1):
                for sz in (-1, 1):
                    centres.append(pos[box] + np.einsum("nij,nj->ni", rot, size[box] * np.array([sx, sy, sz])))
                    radii.append(np.zeros(int(box.sum())))
                    owner.append(idx[box])
    return np.concatenate(centres), np.concatenate(radii), np.concatenate(owner)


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
