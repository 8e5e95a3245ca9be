# follow_0.50.yaml with each follow corrected in flight: the controller compares the lips in the
# frames the wrist camera takes while the arm moves to the bottle with where the goal puts the
# target, and the movement server replans from the moving arm (controller.md, "Corrected in flight").
seed: 5
duration: 300
belt: {speed: 0.50}
camera: {rate: 30}
bottles: {spacing: 0.10, lateral_jitter: 0.02}
pick: {mode: auto, strategy: follow, follow_correction: true,
       home_joints: [1.5051, -1.5092, 1.1449, -1.1889, -1.3096, -1.6388]}
