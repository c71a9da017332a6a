"""Twin room, studies: the geometry study, the rendered calibration, filter tuning."""
