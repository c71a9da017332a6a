"""Controller room: the RAPID programs shipped with the twin (the thesis's, faithful and strict)."""

from controller.programs.thesis import thesis_main
from controller.programs.thesis_data import (
    THESIS_PHOME,
    THESIS_WOBJ_CAMERA,
    thesis_phome,
    thesis_wobj_camera,
)

__all__ = ["THESIS_PHOME", "THESIS_WOBJ_CAMERA", "thesis_main", "thesis_phome", "thesis_wobj_camera"]
