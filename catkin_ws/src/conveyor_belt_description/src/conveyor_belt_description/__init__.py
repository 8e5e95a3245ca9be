"""conveyor_belt_description: the belt's macro (urdf/) and its path geometry (path.py)."""
