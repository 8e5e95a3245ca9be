"""ur5e_pybullet: the PyBullet simulation of the station and its ROS bridge.

ROS-free core modules (importable and testable without a roscore): world, belt, trajectory,
arm, gripper, camera, bottles, faults, simulation. The ROS adapter is ``sim_bridge`` (with
``conversions``); ``nodes/sim_node`` only wires it up. ``node_faults`` kills a node the way a
crash does (the scenario runner's detector-kill fault).
"""
