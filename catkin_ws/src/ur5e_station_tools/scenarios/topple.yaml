# Bottles knocked over on the belt upstream of the camera (issue 25, item 6): each lies on the
# belt and rides on with it, its lip 0.13 m below the lip plane. The controller must tell them
# from standing bottles by how their lips move (perception.off_plane), pass them over with the
# reason "not on the lip plane", and send no pick at one; the report counts them (`toppled`).
seed: 3
duration: 300
belt: {speed: 0.10}
bottles: {spacing: 0.05, lateral_jitter: 0.02}
pick: {mode: auto, strategy: wait}
faults:
  topple: [{t: 30, x: -0.5}, {t: 70, x: -0.5, side: -1}, {t: 110, x: -0.5}, {t: 150, x: -0.5, side: -1},
           {t: 190, x: -0.5}, {t: 230, x: -0.5, side: -1}]
