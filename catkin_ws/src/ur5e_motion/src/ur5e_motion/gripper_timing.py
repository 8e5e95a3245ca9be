"""How much prediction error a waiting grasp tolerates (the original's section 5.4), ROS-free.

The gripper waits open at the predicted point; the bottle's lip (diameter d) slides along the
belt at speed v between the fingers, which close across the belt. The pads (width w along the
belt) catch the lip if, when they touch it, the lip's centre is within (w + d) / 2 of the pads'
centre along the belt.

The original starts the close the gripper's full closing time T before the predicted arrival.
Both fingers travel (stroke - d) / 2 before touching the lip, which takes T (stroke - d) / stroke,
so they touch it T d / stroke *before* the arrival, when the lip is still v T d / stroke short of
the centre. A prediction error e (the bottle arriving e later than predicted, in metres along
the belt) is tolerated while

    -(w + d)/2 + v T d / stroke  <=  e  <=  (w + d)/2 + v T d / stroke

so the tolerated lateness shrinks with the belt speed and vanishes at v = (w + d) stroke / (2 T d):
about 0.10 m/s for the 2F-85 (85 mm, 0.85 s, 20 mm pads, 20 mm lip), the original's limit.
Closing earlier by only the time to contact, T (stroke - d) / stroke, centres the contact and
makes the window symmetric, +-(w + d)/2, at any speed.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List, Sequence


@dataclass(frozen=True)
class GripperSpec:
    """Stroke, finger (pad) width and lip diameter in m, closing time in s."""

    name: str
    stroke: float
    closing_time: float
    finger_width: float
    lip_diameter: float = 0.020

    def __post_init__(self):
        if not (self.stroke > self.lip_diameter > 0 and self.closing_time > 0 and self.finger_width > 0):
            raise ValueError(f"bad gripper spec {self}: need stroke > lip diameter > 0, positive time and width")

    @property
    def time_to_contact(self) -> float:
        """s from the start of a full close until the pads touch the lip."""
        return self.closing_time * (self.stroke - self.lip_diameter) / self.stroke

    @property
    def catch_window(self) -> float:
        """Half-width (m) of the along-belt window in which the pads catch the lip."""
        return (self.finger_width + self.lip_diameter) / 2

    def early_contact_lead(self, speed: float) -> float:
        """m the lip is short of the centre when the pads touch it, closing T before arrival."""
        return speed * self.closing_time * self.lip_diameter / self.stroke

    def tolerated_late(self, speed: float) -> float:
        """How much later (m along the belt) than predicted the bottle may arrive (original timing)."""
        return self.catch_window - self.early_contact_lead(speed)

    def tolerated_early(self, speed: float) -> float:
        """How much earlier (m) than predicted the bottle may arrive (original timing)."""
        return self.catch_window + self.early_contact_lead(speed)

    def tolerated_error(self, speed: float) -> float:
        """The tolerated prediction error either way (m): the smaller side, floored at 0."""
        return max(0.0, min(self.tolerated_late(speed), self.tolerated_early(speed)))

    @property
    def max_speed(self) -> float:
        """Belt speed (m/s) at which a waiting grasp with the original timing tolerates no error."""
        return self.catch_window * self.stroke / (self.closing_time * self.lip_diameter)


def close_overlap_limit(open_gap: float, stroke: float, closing_time: float, lip_diameter: float,
                        clearance: float) -> float:
    """The longest time (s) a waiting grasp's close may start before the arm reaches the grasp
    pose: the fingers, closing at the full stroke's speed (stroke / closing_time) from open_gap,
    must still leave the lip `clearance` on each side when the arm arrives, so that the pads come
    down around the lip and not onto it. 0 where even the open gap leaves no such room."""
    if not (stroke > 0 and closing_time > 0):
        raise ValueError("need a positive stroke and closing time")
    room = open_gap - lip_diameter - 2.0 * clearance
    return max(0.0, room * closing_time / stroke)


#: the four grippers of the original's tables
ORIGINAL_GRIPPERS: List[GripperSpec] = [
    GripperSpec("Robotiq 2F-85", 0.085, 0.85, 0.020),
    GripperSpec("gripper B (110 mm, 0.21 s)", 0.110, 0.21, 0.020),
    GripperSpec("gripper C (140 mm, 0.56 s)", 0.140, 0.56, 0.020),
    GripperSpec("gripper D (145 mm, 0.9 s)", 0.145, 0.90, 0.0175),
]


def table(spec: GripperSpec, speeds: Sequence[float]) -> List[dict]:
    """Rows of the tolerated errors (mm) over belt speeds (m/s)."""
    return [
        {
            "belt_speed": v,
            "tolerated_error_mm": 1000 * spec.tolerated_error(v),
            "late_mm": 1000 * spec.tolerated_late(v),
            "early_mm": 1000 * spec.tolerated_early(v),
            "centred_mm": 1000 * spec.catch_window,
        }
        for v in speeds
    ]


def format_table(spec: GripperSpec, speeds: Sequence[float]) -> str:
    lines = [
        f"{spec.name}: stroke {spec.stroke * 1000:.0f} mm, closing time {spec.closing_time:.2f} s, "
        f"finger width {spec.finger_width * 1000:.1f} mm, lip {spec.lip_diameter * 1000:.1f} mm; "
        f"time to contact {spec.time_to_contact:.3f} s; limit {spec.max_speed:.3f} m/s",
        "  belt m/s | tolerated error mm | late mm | early mm | centred close +- mm",
    ]
    for r in table(spec, speeds):
        lines.append(f"  {r['belt_speed']:8.2f} | {r['tolerated_error_mm']:18.1f} | {r['late_mm']:7.1f} | "
                     f"{r['early_mm']:8.1f} | {r['centred_mm']:8.1f}")
    return "\n".join(lines)
