"""Twin room: region rendering — a camera's image re-rendered only where something moved, pixel for pixel the
full render.

In the thesis's station nothing but the target (and the operator's hand) moves in the cameras' view, and the
lamp casts no shadow and no material reflects: a pixel shows the static scene unless a moving geom is in
front of it there, and a moving geom's colour does not depend on the static scene. `RegionCache` keeps, per
camera, the static scene's image and depth (rendered once, without the moving geoms, and again when the
lighting or a static geom changes), and per frame

1. projects spheres that hold every geom that can move (a geom of a body with a joint, or a mocap body:
   `BoundingSpheres`) into the ideal (pinhole) image — the corners of each sphere's camera-aligned bounding
   cube, so the box contains the geom's whole image — and takes the union of these boxes now and at the last
   frame (what appears and what disappears), plus a margin;
2. renders the moving geoms alone (`WindowRenderer`) with the full frame's viewport — the same vertex
   positions, so the same fragments, colours and depths as in the full render; a moved viewport or an
   off-axis camera changes the rasteriser's rounding and grey levels by one here and there — and reads back
   the window's colour and depth only;
3. composites: where a moving fragment is nearer than the static depth, its grey; elsewhere the static
   scene's (a moving fragment at exactly the static depth would be decided by the draw order: the frame is
   rendered whole instead, and counted);
4. re-applies the inverse distortion map only on the tiles of the distorted image whose sources touch the
   window (each 16 x 16 tile's source box is precomputed), reading the full cached ideal image, so every
   remapped pixel is the one the full frame would give.

A frame whose moving geoms have the last frame's poses and looks (and the lights theirs) is the last frame: it is
not rendered (in the thesis-demo, 19 images of 313: the target and the robot at rest between moves).

The software rasteriser clears and shades every pixel of its buffer, and the viewport must be the full
frame's, so the buffer spans from the frame's bottom-left corner to the window: a window near the top right
costs more than one near the bottom left (measured on this 2-core machine, 1280 x 960: 1-3 ms a window, 9 ms
the full frame). A full frame is rendered instead (and counted) for the first frame, when a moving geom
crosses the camera's near or far plane, at a depth tie, and when the window would cover more than
`FULL_ABOVE` of the frame. A scene with a transparent or reflecting material, or a light that casts shadows,
is rendered whole every frame. ``tests/twin/test_region.py`` checks every image against the full render.
"""

from __future__ import annotations

import math

import cv2
import mujoco
import numpy as np

from twin.world.render import check_gl_platform, gl_failure

#: Pixels added around the projected box (rasterisation covers a pixel whose centre is inside a triangle).
MARGIN_PX = 3
#: Window sizes are rounded up to a multiple of this.
QUANTUM_PX = 16
#: A window larger than this fraction of the frame is rendered as the full frame (then it costs as much).
FULL_ABOVE = 0.35
#: The window buffer's sides are multiples of this (fewer resizes).
BUFFER_STEP_PX = 64
TILE_PX = 16
#: The geom group a hidden geom is moved to while a scene is updated (MjvOption draws groups 0-2 only).
HIDDEN_GROUP = 5


_NONE = np.zeros(0, dtype=np.int64)  # no geom hidden


def moving_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Geoms whose pose can change during a run: those of bodies with a joint (or below one) or mocap."""
    moving_body = np.zeros(model.nbody, bool)
    for b in range(1, model.nbody):
        parent = model.body_parentid[b]
        moving_body[b] = model.body_jntnum[b] > 0 or model.body_mocapid[b] >= 0 or moving_body[parent]
    return np.array([g for g in range(model.ngeom) if moving_body[model.geom_bodyid[g]]], dtype=np.int64)


class WindowRenderer:
    """An offscreen buffer in which a camera's full frame is rendered with some geoms hidden, and a window of
    it read back (colour and depth). The viewport is the full frame's, so that every fragment is the full
    render's; the buffer only needs to reach the window (`fit`), and a smaller buffer is cheaper to clear.
    One renderer serves both cameras of a rig."""

    def __init__(self, model: mujoco.MjModel, bw: int, bh: int):
        from mujoco import gl_context

        m = model
        keep = (m.vis.global_.offwidth, m.vis.global_.offheight)
        m.vis.global_.offwidth, m.vis.global_.offheight = bw, bh  # the buffer's size is read at context creation
        check_gl_platform(bw, bh)
        self._gl = None
        try:
            self._gl = gl_context.GLContext(bw, bh)
            self._gl.make_current()
            self._ctx = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_150.value)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._ctx)
        except Exception as exc:  # no EGL library, no device...
            if self._gl is not None:
                self._gl.free()
                self._gl = None
            raise gl_failure(bw, bh, exc) from exc
        finally:
            m.vis.global_.offwidth, m.vis.global_.offheight = keep
        self.model, self.bw, self.bh = m, bw, bh
        self.resizes = 0
        self._scene = mujoco.MjvScene(m, maxgeom=10000)
        self._opt = mujoco.MjvOption()
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED

    def fit(self, w: int, h: int) -> None:
        """A buffer of at least w x h px (rounded up to `BUFFER_STEP_PX`); one more than twice the area it needs
        is shrunk (a resize costs 0.05-2 ms, a new context 70 ms)."""
        bw = BUFFER_STEP_PX * math.ceil(w / BUFFER_STEP_PX)
        bh = BUFFER_STEP_PX * math.ceil(h / BUFFER_STEP_PX)
        if bw > self.bw or bh > self.bh or self.bw * self.bh > 2 * bw * bh:
            self._gl.make_current()
            mujoco.mjr_resizeOffscreen(bw, bh, self._ctx)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._ctx)
            self.bw, self.bh = bw, bh
            self.resizes += 1

    def render(self, data: mujoco.MjData, cid: int, sw: int, sh: int, f_px: float, hide: np.ndarray,
               x0: int, y0: int, w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
        """The RGB and depth of the window (x0, y0, w, h) (image rows, from the top) of camera ``cid``'s
        sw x sh frame (focal length f_px, centred), rendered without the geoms ``hide``."""
        m = self.model
        b = sh - y0 - h  # OpenGL counts rows from the bottom
        self.fit(x0 + w, b + h)
        m.cam_resolution[cid] = (sw, sh)
        m.cam_sensorsize[cid] = (float(sw), float(sh))
        m.cam_intrinsic[cid] = (f_px, f_px, 0.0, 0.0)
        self._cam.fixedcamid = cid
        self._gl.make_current()
        groups = m.geom_group[hide].copy()
        m.geom_group[hide] = HIDDEN_GROUP  # a group MjvOption does not draw by default
        try:
            mujoco.mjv_updateScene(m, data, self._opt, None, self._cam, mujoco.mjtCatBit.mjCAT_ALL.value, self._scene)
        finally:
            m.geom_group[hide] = groups
        mujoco.mjr_render(mujoco.MjrRect(0, 0, sw, sh), self._scene, self._ctx)
        rgb = np.empty((h, w, 3), np.uint8)
        depth = np.empty((h, w), np.float32)
        mujoco.mjr_readPixels(rgb, depth, mujoco.MjrRect(x0, b, w, h), self._ctx)
        return rgb[::-1], depth[::-1]

    def close(self) -> None:
        if self._gl is not None:
            self._ctx.free()
            self._gl.free()
            self._gl = None


def region_blockers(m: mujoco.MjModel) -> list[str]:
    """What makes a pixel depend on more than the nearest surface (then every frame is rendered whole)."""
    out = []
    rgba = np.where((m.geom_matid >= 0)[:, None], m.mat_rgba[np.maximum(m.geom_matid, 0)], m.geom_rgba)
    if np.any(rgba[:, 3] < 1.0) or np.any(m.geom_rgba[:, 3] < 1.0):
        out.append("a transparent geom")
    if m.nmat and np.any(m.mat_reflectance > 0):
        out.append("a reflecting material")
    if m.nlight and np.any(m.light_castshadow):
        out.append("a light that casts shadows")
    if m.nlight and np.any(m.light_bodyid > 0):
        out.append("a light on a body")
    return out


class RegionCache:
    """The region renderer of one camera (see the module docstring); `image` gives the distorted gray."""

    def __init__(self, scene, camera: str, src_size: tuple[int, int], f_px: float, maps, mx=None, my=None,
                 out_size: tuple[int, int] | None = None, window: WindowRenderer | None = None):
        """``window``: the renderer of every frame, whole or by window (the rig's, shared by its cameras); None makes
        one."""
        self.scene, self.camera = scene, camera
        m = scene.model
        self.sw, self.sh = src_size
        self.f = float(f_px)
        self.maps = maps  # the camera's fixed-point remap maps (None: no distortion)
        self.out_w, self.out_h = out_size or src_size
        self.cid = m.camera(camera).id
        self.geoms = moving_geoms(m)
        self._spheres = BoundingSpheres(m, self.geoms)
        self.static = np.setdiff1d(np.arange(m.ngeom), self.geoms)
        self.near_m = float(m.vis.map.znear * m.stat.extent)
        self.far_m = float(m.vis.map.zfar * m.stat.extent)
        self.blockers = region_blockers(m)
        self.reset()
        self._tiles = None if maps is None else _tile_sources(mx, my, TILE_PX)
        self._own_window = window is None
        self.window = window if window is not None else WindowRenderer(m, 160, 160)

    def reset(self) -> None:
        """Forget the frames (the next image is a first frame, rendered whole) and the counts, as a new cache;
        the renderer, the maps and the tiles' sources stay (`twin.world.kept`)."""
        self._ideal: np.ndarray | None = None
        self._out: np.ndarray | None = None
        self._bg: tuple[np.ndarray, np.ndarray] | None = None  # the static scene's ideal gray and depth
        self._bg_key: bytes | None = None
        self._last_box: tuple[int, int, int, int] | None = None
        self._last_moving: bytes | None = None  # the moving geoms' poses and looks at the last frame (`_moving_key`)
        self._geom_boxes = None  # (u0, u1, v0, v1, behind) of each moving geom at the last `_box_now`
        self.left_out = 0  # moving geoms the windows' renders left out (their box missed the window), all told
        self.counts = {"region": 0, "full": 0, "fallback": 0}
        #: what the last `image` changed in the distorted image: (u0, v0, u1, v1), () for nothing, None for all
        self.changed: tuple[int, int, int, int] | tuple[()] | None = None

    # ------------------------------------------------------------------ geometry
    def _box_now(self) -> tuple[int, int, int, int] | None | str:
        """The ideal-image box (x0, y0, x1, y1) holding every moving geom's image, "none" when none is in
        front of the camera, or None when a geom crosses the camera's near or far plane."""
        d = self.scene.data
        ng = len(self.geoms)
        self._geom_boxes = None  # each moving geom's box, for the window's render (`_hidden_for`)
        if ng == 0:
            return "none"
        c = d.cam_xpos[self.cid]
        R = d.cam_xmat[self.cid].reshape(3, 3)
        spheres = self._spheres
        centres, r, owner = spheres.centres(d), spheres.radii, spheres.owner
        p = (centres - c) @ R  # camera frame: x right, y up, looking along -z
        depth = -p[:, 2]
        near = self.near_m
        if np.all(depth + r <= near):
            self._geom_boxes = (np.full(ng, np.inf), np.full(ng, -np.inf), np.full(ng, np.inf), np.full(ng, -np.inf),
                                np.zeros(ng, bool))  # all behind the camera: none draws a fragment
            return "none"
        if np.any((depth - r <= near) & (depth + r > near)) or np.any(depth + r >= self.far_m):
            return None  # a sphere across the near plane (no bounded image) or reaching the far one
        front = depth - r > near
        # a geom with spheres on both sides of the near plane is always drawn (its hull may cross the plane)
        behind = np.zeros(ng, bool)
        behind[owner[~front]] = True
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
        g0, g1 = np.full(ng, np.inf), np.full(ng, -np.inf)
        h0, h1 = np.full(ng, np.inf), np.full(ng, -np.inf)
        if len(owner):  # the spheres are grouped by geom: each geom's extremes over its run of spheres
            starts = _group_starts(owner)
            seen_geoms = owner[starts]
            g0[seen_geoms] = np.minimum.reduceat(u0, starts)
            g1[seen_geoms] = np.maximum.reduceat(u1, starts)
            h0[seen_geoms] = np.minimum.reduceat(v0, starts)
            h1[seen_geoms] = np.maximum.reduceat(v1, starts)
        self._geom_boxes = (g0, g1, h0, h1, behind)
        seen = (g1 > 0) & (g0 < self.sw) & (h1 > 0) & (h0 < self.sh)
        if not np.any(seen):
            return "none"
        x0, x1 = max(int(math.floor(g0[seen].min())), 0), min(int(math.ceil(g1[seen].max())), self.sw)
        y0, y1 = max(int(math.floor(h0[seen].min())), 0), min(int(math.ceil(h1[seen].max())), self.sh)
        return x0, y0, x1, y1

    def _hidden_for(self, x0: int, y0: int, w: int, h: int) -> np.ndarray:
        """The geoms the window's render leaves out: the static ones, and the moving ones whose box misses the
        window (the image of a geom is inside its box, so it has no fragment there: the window's pixels are
        the same, and the robot's links out of view are not drawn)."""
        boxes = self._geom_boxes
        if boxes is None:
            return self.static
        g0, g1, h0, h1, behind = boxes
        hit = behind | ((g1 > x0) & (g0 < x0 + w) & (h1 > y0) & (h0 < y0 + h))
        if hit.all():
            return self.static
        self.left_out += int(np.count_nonzero(~hit))
        return np.concatenate([self.static, self.geoms[~hit]])

    def _window(self, box):
        """The box grown to a quantised size, kept inside the image."""
        x0, y0, x1, y1 = box
        w = min(self.sw, QUANTUM_PX * math.ceil((x1 - x0) / QUANTUM_PX))
        h = min(self.sh, QUANTUM_PX * math.ceil((y1 - y0) / QUANTUM_PX))
        x0 = min(x0, self.sw - w)
        y0 = min(y0, self.sh - h)
        return x0, y0, w, h

    def _scene_key(self) -> bytes:
        """What the static image depends on besides the static geoms' poses: lights, materials, the static
        geoms' looks and poses, the camera (compared every frame: a change re-renders the static scene)."""
        m, d = self.scene.model, self.scene.data
        st = self.static
        parts = [m.light_pos, m.light_dir, m.light_diffuse, m.light_ambient, m.light_specular, m.light_active,
                 m.mat_rgba, m.mat_emission, m.mat_specular, m.mat_shininess, m.geom_rgba[st], m.geom_size[st],
                 m.geom_matid[st], m.geom_group[st], d.geom_xpos[st], d.geom_xmat[st], d.cam_xpos[self.cid],
                 d.cam_xmat[self.cid], m.vis.headlight.ambient, m.vis.headlight.diffuse, m.vis.headlight.specular,
                 np.array([m.vis.headlight.active])]
        return b"".join(np.ascontiguousarray(a).tobytes() for a in parts)

    def _moving_key(self) -> bytes:
        """What the moving geoms' image depends on: their poses and looks, and the lights' poses (a frame whose key,
        and `_scene_key`, equal the last frame's is the last frame)."""
        m, d, g = self.scene.model, self.scene.data, self.geoms
        parts = [d.geom_xpos[g], d.geom_xmat[g], m.geom_rgba[g], m.geom_size[g], m.geom_matid[g], m.geom_group[g],
                 m.geom_type[g], m.geom_dataid[g], d.light_xpos, d.light_xdir]
        return b"".join(np.ascontiguousarray(a).tobytes() for a in parts)

    # ------------------------------------------------------------------ rendering
    def _render_full(self) -> None:
        """The whole frame, every geom drawn: by the window's renderer at the frame's size (the backend's image,
        pixel for pixel: `tests/twin/test_region.py`), so that a run by region makes no renderer of the backend's
        (a GL context and its first frame's shaders per camera: about 0.15 s each on this 2-core machine)."""
        rgb, _ = self.window.render(self.scene.data, self.cid, self.sw, self.sh, self.f, _NONE, 0, 0, self.sw, self.sh)
        self._ideal = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        self._out = self._ideal if self.maps is None else cv2.remap(
            self._ideal, self.maps[0], self.maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)

    def _render_background(self) -> None:
        rgb, depth = self.window.render(self.scene.data, self.cid, self.sw, self.sh, self.f, self.geoms,
                                             0, 0, self.sw, self.sh)
        self._bg = (cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), depth)

    def _render_window(self, x0: int, y0: int, w: int, h: int) -> bool:
        """Composite the moving geoms over the static scene in the window; False at a depth tie."""
        rgb, depth = self.window.render(self.scene.data, self.cid, self.sw, self.sh, self.f,
                                        self._hidden_for(x0, y0, w, h), x0, y0, w, h)
        bg_gray, bg_depth = self._bg
        win = (slice(y0, y0 + h), slice(x0, x0 + w))
        static_depth = bg_depth[win]
        covered = depth < 1.0  # the cleared depth: no moving fragment
        nearer = covered & (depth < static_depth)
        if np.any(covered & (depth == static_depth)):
            return False  # which one the full render shows depends on the draw order
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        self._ideal[win] = np.where(nearer, gray, bg_gray[win])
        if self.maps is None:
            self.changed = (x0, y0, x0 + w, y0 + h)
            return True
        tx0, ty0, tx1, ty1 = self._tiles
        hit = (tx0 < x0 + w) & (tx1 >= x0) & (ty0 < y0 + h) & (ty1 >= y0)  # sources touch the window
        rows, cols = np.nonzero(hit)
        if len(rows) == 0:
            self.changed = ()
            return True
        v0, v1 = rows.min() * TILE_PX, min((rows.max() + 1) * TILE_PX, self.out_h)
        u0, u1 = cols.min() * TILE_PX, min((cols.max() + 1) * TILE_PX, self.out_w)
        self.changed = (u0, v0, u1, v1)
        self._out[v0:v1, u0:u1] = cv2.remap(self._ideal, self.maps[0][v0:v1, u0:u1], self.maps[1][v0:v1, u0:u1],
                                            cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        return True

    def image(self) -> np.ndarray:
        """The distorted grayscale image at the scene's current state (uint8; a view of the cache: copy it to
        keep it past the next call)."""
        self.changed = None
        if self.blockers:
            self.counts["full"] += 1
            self._render_full()
            return self._out
        key = self._scene_key()
        moving = self._moving_key()
        still, self._last_moving = moving == self._last_moving, moving
        if still and self._ideal is not None and key == self._bg_key:
            self.counts["region"] += 1  # nothing moved since the last frame and nothing else changed: its frame
            self.changed = ()  # (the last frame's geom boxes and box still hold)
            return self._out
        box = self._box_now()
        if self._ideal is None or box is None or key != self._bg_key:
            self.counts["fallback"] += 1
            self._render_full()
            if key != self._bg_key:
                self._render_background()
                self._bg_key = key
            self._last_box = box if isinstance(box, tuple) else None
            return self._out
        if box == "none" and self._last_box is None:
            self.counts["region"] += 1  # nothing moving in view, now or before: the cached frame is the frame
            self.changed = ()
            return self._out
        boxes = [b for b in (box, self._last_box) if isinstance(b, tuple)]
        union = (min(b[0] for b in boxes), min(b[1] for b in boxes), max(b[2] for b in boxes), max(b[3] for b in boxes))
        x0, y0, w, h = self._window(union)
        if w * h > FULL_ABOVE * self.sw * self.sh:
            self.counts["full"] += 1
            self._render_full()
        elif self._render_window(x0, y0, w, h):
            self.counts["region"] += 1
        else:
            self.counts["fallback"] += 1
            self.changed = None
            self._render_full()
        self._last_box = box if isinstance(box, tuple) else None
        return self._out

    def close(self) -> None:
        if self._own_window:
            self.window.close()


class BoundingSpheres:
    """Spheres whose convex hull holds each geom, and the index (into ``geoms``) of the geom each belongs to: a
    sphere itself; a capsule or a cylinder, the spheres of its radius at both ends of its axis; a box, its
    eight corners; anything else, its bounding sphere (``geom_rbound``). The image of a geom is then inside
    the hull of its spheres' images (the projection of a convex hull is the hull of the projections).

    The spheres' offsets in their geom's frame and their radii depend on the model alone and are laid out once
    (grouped by geom); a frame's centres are one product of the geoms' rotations with the offsets."""

    def __init__(self, m: mujoco.MjModel, geoms: np.ndarray):
        G = mujoco.mjtGeom
        owner, offsets, radii = [], [], []
        line, box, sphere = {int(G.mjGEOM_CAPSULE), int(G.mjGEOM_CYLINDER)}, int(G.mjGEOM_BOX), int(G.mjGEOM_SPHERE)
        for i, g in enumerate(geoms):
            t, size = int(m.geom_type[g]), m.geom_size[g]
            if t in line:
                pts, r = [(0.0, 0.0, size[1]), (0.0, 0.0, -size[1])], size[0]
            elif t == box:
                pts = [(sx * size[0], sy * size[1], sz * size[2]) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
                r = 0.0
            else:
                pts, r = [(0.0, 0.0, 0.0)], (size[0] if t == sphere else m.geom_rbound[g])
            owner += [i] * len(pts)
            offsets += pts
            radii += [r] * len(pts)
        self.owner = np.array(owner, dtype=np.int64)
        self.geom = np.asarray(geoms, dtype=np.int64)[self.owner]
        self.offsets = np.array(offsets, dtype=np.float64).reshape(-1, 3)
        self.radii = np.array(radii, dtype=np.float64)

    def centres(self, d: mujoco.MjData) -> np.ndarray:
        g = self.geom
        return d.geom_xpos[g] + np.einsum("nij,nj->ni", d.geom_xmat[g].reshape(-1, 3, 3), self.offsets)


def _group_starts(owner: np.ndarray) -> np.ndarray:
    """The first index of each run of equal values in ``owner`` (sorted)."""
    return np.flatnonzero(np.concatenate(([True], owner[1:] != owner[:-1])))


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
