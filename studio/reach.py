"""Which locations the arm can serve: :mod:`core.control.reach` (the studio marks the verdicts)."""

from core.control.reach import (  # noqa: F401 (the studio's names for them)
    ANGLE_TOL,
    AXIS_CLEARANCE,
    DAMPING,
    ITERATIONS,
    POSITION_TOL,
    YAWS,
    Reach,
    location_poses,
    pose_reachable,
    reach_map,
    reach_of,
    solve_ik,
    unreachable,
)
