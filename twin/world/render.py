"""Twin room: offscreen pinhole renderers of the scene's cameras — MuJoCo's and pyrender's, one interface.

A backend renders an ideal pinhole RGB image of one of the scene's cameras, at the scene's current state,
for a given image size and focal length (principal point at the image centre). The C270 model in
`twin.world.cameras` asks for an oversized image and distorts it.
"""

from __future__ import annotations

import logging
import os

import mujoco
import numpy as np

from twin.errors import ConfigError, RenderError
from twin.station.config import CAMERA_NAMES, CV_TO_MUJOCO_CAMERA
from twin.world.scene import Scene

log = logging.getLogger(__name__)

RENDERERS = ("mujoco", "pyrender")


def _platform() -> str:
    """The GL platform MuJoCo chose when it was first imported (egl, osmesa, glfw...)."""
    return getattr(getattr(mujoco, "GLContext", None), "__module__", "").rsplit(".", 1)[-1]


def check_gl_platform(width: int, height: int) -> None:
    """Refuse, in one line, a GL platform that cannot work here before MuJoCo tries it (GLFW without a display
    aborts the process in MuJoCo's native code): a program that imported mujoco before twin, with MUJOCO_GL unset,
    has GLFW (`twin` sets EGL before importing MuJoCo)."""
    if _platform() == "glfw" and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise RenderError(f"cannot create an offscreen {width}x{height} MuJoCo renderer: MuJoCo chose GLFW when it was "
                          "first imported (MUJOCO_GL was not set then) and there is no display; import twin before "
                          "mujoco, or set MUJOCO_GL=egl before either")


def gl_failure(width: int, height: int, exc: Exception) -> RenderError:
    """The one-line error of an offscreen GL context MuJoCo could not make: the platform it chose, and what to
    install."""
    first = " ".join(str(exc).split())[:160]
    return RenderError(f"cannot create an offscreen {width}x{height} MuJoCo renderer on {_platform() or 'no platform'} "
                       f"(MUJOCO_GL={os.environ.get('MUJOCO_GL')}): {first}; for EGL install libegl1, libegl-mesa0 "
                       "and libgl1-mesa-dri")


def _srgb_to_linear_lut() -> np.ndarray:
    c = np.arange(256) / 255.0
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)  # the sRGB transfer function
    return np.clip(np.rint(lin * 255.0), 0, 255).astype(np.uint8)


_SRGB_TO_LINEAR = _srgb_to_linear_lut()


class MujocoBackend:
    """MuJoCo's offscreen renderer (EGL), multisampling off."""

    name = "mujoco"

    def __init__(self, scene: Scene):
        self.scene = scene
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}

    def _renderer(self, width: int, height: int) -> mujoco.Renderer:
        key = (width, height)
        if key not in self._renderers:
            m = self.scene.model
            m.vis.global_.offwidth = max(m.vis.global_.offwidth, width)
            m.vis.global_.offheight = max(m.vis.global_.offheight, height)
            check_gl_platform(width, height)
            try:
                self._renderers[key] = mujoco.Renderer(m, height=height, width=width)
            except Exception as exc:
                raise gl_failure(width, height, exc) from exc
        return self._renderers[key]

    def _set_intrinsics(self, camera: str, width: int, height: int, f_px: float) -> int:
        m = self.scene.model
        cid = m.camera(camera).id
        m.cam_resolution[cid] = (width, height)
        m.cam_sensorsize[cid] = (float(width), float(height))
        m.cam_intrinsic[cid] = (f_px, f_px, 0.0, 0.0)
        return cid

    def rgb(self, camera: str, width: int, height: int, f_px: float) -> np.ndarray:
        _check_camera(camera)
        self._set_intrinsics(camera, width, height, f_px)
        r = self._renderer(width, height)
        r.update_scene(self.scene.data, camera=camera)
        return r.render()

    def segmentation(self, camera: str, width: int, height: int, f_px: float) -> np.ndarray:
        """H x W geom ids seen by a camera (-1 where nothing is)."""
        _check_camera(camera)
        self._set_intrinsics(camera, width, height, f_px)
        r = self._renderer(width, height)
        r.enable_segmentation_rendering()
        try:
            r.update_scene(self.scene.data, camera=camera)
            seg = r.render()
        finally:
            r.disable_segmentation_rendering()
        ids = seg[:, :, 0].astype(np.int64)
        ids[seg[:, :, 1] != int(mujoco.mjtObj.mjOBJ_GEOM)] = -1
        return ids

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()


class PyrenderBackend:
    """pyrender (EGL) drawing the same geoms, lights and cameras as the MuJoCo model, for cross-checks.

    Geoms are rebuilt once as trimesh primitives (sphere, box, cylinder, capsule, plane) with their
    colour; each render copies the geoms' current poses from MuJoCo's data. The lamp becomes a
    directional light, MuJoCo's ambient and emission become pyrender's ambient light and emissive factor.
    """

    name = "pyrender"

    def __init__(self, scene: Scene):
        os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
        try:
            import pyrender
            import trimesh
        except ModuleNotFoundError as exc:
            raise RenderError(f"the pyrender renderer needs the package's extra: pip install 'irb120-twin[pyrender]' "
                              f"(or uv sync in the checkout), then PyOpenGL >= 3.1.10 over pyrender's pin ({exc.name} "
                              "is missing; the default renderer, mujoco, needs neither)") from exc
        except Exception as exc:  # pragma: no cover - depends on the machine's GL
            raise RenderError(f"pyrender is not usable here: {exc}") from exc
        self._pyrender, self._trimesh = pyrender, trimesh
        self.scene = scene
        m = scene.model
        mujoco.mj_kinematics(m, scene.data)
        self._pscene = pyrender.Scene(bg_color=[0, 0, 0, 1], ambient_light=[0.0, 0.0, 0.0])
        self._nodes = []
        for g in range(m.ngeom):
            mesh = self._geom_mesh(g)
            if mesh is not None:
                self._nodes.append((g, self._pscene.add(mesh, pose=self._geom_pose(g))))
        lamp = m.light("lamp").id
        d = -np.array(m.light_dir[lamp])
        z = d / np.linalg.norm(d)  # pyrender lights shine along their -z
        x = np.cross([0.0, 1.0, 0.0], z)
        x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-9 else np.array([1.0, 0.0, 0.0])
        pose = np.eye(4)
        pose[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        # MuJoCo: ambient + diffuse * cos; pyrender's directional intensity is in lux-like units of 1 per
        # unit colour, its ambient is added to every surface: the same two terms
        self._pscene.add(pyrender.DirectionalLight(color=np.ones(3), intensity=float(m.light_diffuse[lamp][0]) * np.pi),
                         pose=pose)
        self._pscene.ambient_light = np.zeros(3)  # folded into each material's emissive colour
        self._cam_node = None

    def _geom_mesh(self, g: int):
        m, tm, pr = self.scene.model, self._trimesh, self._pyrender
        t = m.geom_type[g]
        size = m.geom_size[g]
        G = mujoco.mjtGeom
        if t == G.mjGEOM_SPHERE:
            shape = tm.creation.icosphere(subdivisions=6, radius=size[0])
        elif t == G.mjGEOM_BOX:
            shape = tm.creation.box(extents=2 * size[:3])
        elif t == G.mjGEOM_CYLINDER:
            shape = tm.creation.cylinder(radius=size[0], height=2 * size[1], sections=48)
        elif t == G.mjGEOM_CAPSULE:
            shape = tm.creation.capsule(radius=size[0], height=2 * size[1], count=[24, 24])
        elif t == G.mjGEOM_PLANE:
            shape = tm.creation.box(extents=[2 * size[0], 2 * size[1], 1e-4])
        else:
            log.warning("pyrender backend: geom %d of type %s is not drawn", g, t)
            return None
        mat_id = m.geom_matid[g]
        rgba = np.array(m.mat_rgba[mat_id] if mat_id >= 0 else m.geom_rgba[g], dtype=float)
        emission = float(m.mat_emission[mat_id]) if mat_id >= 0 else 0.0
        # MuJoCo's constant terms (emission + the lamp's ambient) as pyrender's emissive colour, given in
        # sRGB since pyrender decodes it; the lamp's diffuse term comes from pyrender's directional light
        const = np.clip(rgba[:3] * (emission + float(m.light_ambient[m.light("lamp").id][0])), 0.0, 1.0)
        const_srgb = np.where(const <= 0.0031308, 12.92 * const, 1.055 * const ** (1 / 2.4) - 0.055)
        material = pr.MetallicRoughnessMaterial(baseColorFactor=rgba, metallicFactor=0.0, roughnessFactor=1.0,
                                                emissiveFactor=const_srgb)
        return pr.Mesh.from_trimesh(shape, material=material, smooth=t in (G.mjGEOM_SPHERE, G.mjGEOM_CAPSULE))

    def _geom_pose(self, g: int) -> np.ndarray:
        d = self.scene.data
        T = np.eye(4)
        T[:3, :3] = d.geom_xmat[g].reshape(3, 3)
        T[:3, 3] = d.geom_xpos[g]
        return T

    def rgb(self, camera: str, width: int, height: int, f_px: float) -> np.ndarray:
        _check_camera(camera)
        pr = self._pyrender
        for g, node in self._nodes:
            self._pscene.set_pose(node, self._geom_pose(g))
        d = self.scene.data
        cid = self.scene.model.camera(camera).id
        pose = np.eye(4)
        pose[:3, :3] = d.cam_xmat[cid].reshape(3, 3)  # MuJoCo camera axes = OpenGL camera axes
        pose[:3, 3] = d.cam_xpos[cid]
        cam = pr.IntrinsicsCamera(fx=f_px, fy=f_px, cx=width / 2.0, cy=height / 2.0, znear=0.05, zfar=20.0)
        if self._cam_node is not None:
            self._pscene.remove_node(self._cam_node)
        self._cam_node = self._pscene.add(cam, pose=pose)
        renderer = _pyrender_renderer(pr, width, height)
        color, _ = renderer.render(self._pscene, flags=pr.RenderFlags.SKIP_CULL_FACES)
        # pyrender writes sRGB-encoded colour; MuJoCo writes its lighting sum linearly: decode to match
        return _SRGB_TO_LINEAR[np.ascontiguousarray(color[:, :, :3])]

    def close(self) -> None:
        """Drop the scene; the process's pyrender context stays (see `_pyrender_renderer`)."""
        self._nodes.clear()


_PYRENDER = {}


def _pyrender_renderer(pr, width: int, height: int):
    """One pyrender OffscreenRenderer per process, resized as needed. Deleting one calls eglTerminate on
    the shared EGL display, which would also end MuJoCo's contexts in the same process: it is never deleted."""
    r = _PYRENDER.get("renderer")
    if r is None:
        r = _PYRENDER["renderer"] = pr.OffscreenRenderer(width, height)
    r.viewport_width, r.viewport_height = width, height
    return r


def _check_camera(camera: str) -> None:
    if camera not in CAMERA_NAMES:
        raise RenderError(f"unknown camera {camera!r}: the scene has {', '.join(CAMERA_NAMES)}")


def make_backend(name: str, scene: Scene):
    if name == "mujoco":
        return MujocoBackend(scene)
    if name == "pyrender":
        return PyrenderBackend(scene)
    raise ConfigError(f"unknown renderer {name!r}: valid are {', '.join(RENDERERS)}")


__all__ = ["CV_TO_MUJOCO_CAMERA", "MujocoBackend", "PyrenderBackend", "RENDERERS", "make_backend"]
