"""Twin room, the world (MuJoCo): the scene, rendering, the C270 cameras, physics."""
