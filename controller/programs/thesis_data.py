"""Controller room: the thesis's RAPID data, as printed in appendix B of the seed (numbers carried over verbatim)."""

from __future__ import annotations

from controller.rapid.data import RobTarget, WobjData

# The thesis's RAPID data, as printed in appendix B of the seed (numbers carried over verbatim).
THESIS_WOBJ_CAMERA = '[FALSE,TRUE,"", [[0,0,0],[1,0,0,0]], [[0,0,2000],[0,0.707106781,0.707106781,0]]]'


THESIS_PHOME = (
    "[[-277.49,158.75,1495.41],[0.978243,-0.000442788,-0.00037621, 0.207462],[-1,0,0,0],"
    "[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]]"
)


def thesis_wobj_camera() -> WobjData:
    """``Wobj_camera`` of the thesis: the left-camera frame, 2000 mm above the base, z pointing down."""
    return WobjData.parse(THESIS_WOBJ_CAMERA)


def thesis_phome() -> RobTarget:
    """``pHome`` of the thesis, in ``Wobj_camera``."""
    return RobTarget.parse(THESIS_PHOME)
