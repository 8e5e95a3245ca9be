"""ur5e_controller: detection, controller and movement nodes (camera-only; not implemented yet)."""
