"""Constraint and controller parameters: thesis Table 6.2 and Table 6.3 as defaults.

Values not in the tables (marked "ours") are choices this implementation had to make.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ConstraintParams:
    """Table 6.2 (gains eta, safe distances)."""

    # joint limits W(qdot): k (beta q_max' - q)/T >= qdot >= k (beta q_min' - q)/T, see JointPositionLimits
    joint_gain: float = 0.1  # k
    joint_range: float = 0.98  # beta
    # walls and table W(pi_1..3) (eq. 4.8)
    env_eta: float = 5.0
    env_safe: float = 0.05
    # squared target region W(pi_4..7)
    square_eta: float = 1.0
    square_safe: float = 0.0
    # object cylinders W(c_j) (eqs. 4.9-4.10): radius derived from the object size (R = l sqrt(2)/2)
    object_eta_line: float = 5.0
    object_eta_plane: float = 5.0
    object_cut_height: float = 0.15  # d_pi,safe: height of the cut plane above the table top (our reading)
    # robot z-axis cylinder W(l_z) (eq. 4.11)
    axis_eta: float = 5.0
    axis_radius: float = 0.15
    # object centre line W(l_object) (eq. 4.12): gain pulling back onto the line (ours)
    line_gain: float = 10.0
    # end-effector approach-axis line-cone W(l_z,cone)
    cone_eta: float = 50.0
    cone_angle: float = 0.1
    # enforced this much (rad) inside cone_angle (ours, like d_pi,safe of eq. 4.8): riding the boundary at
    # speed, the servoed arm overshot the enforced angle by up to 2.4 mrad (tidy scene, campaigns), and an
    # exact pre-move tilting fast towards it right after a crossing post-place move by 3.0 mrad (2 mrad then)
    cone_safe: float = 0.003
    # an object that tips more easily than the cube narrows the line-cone while it is handled (ours, issue 20): at most
    # this fraction of its tip-over angle atan(w/h) (w its least horizontal width, h its height). A pencil of 2 x 2 x 15 cm
    # let go at the cube's 0.1 rad tilt landed on an edge and fell over; the cube's 45° and a bottle's 18° leave 0.1 rad.
    cone_tip_fraction: float = 1.0 / 3.0
    # circular target region point-cone W(l_cone^point) (eq. 4.23); r = r_d comes from the scene
    point_cone_eta: float = 50.0
    # every point-cone (regions of interest, free space) is enforced this much (m) inside its trunk (ours, like
    # d_pi,safe of eq. 4.8): riding a flat cone's boundary the servoed arm overshot it by up to 1.4 mm
    point_cone_safe: float = 0.001
    # extra room (m) given to the region of interest at the start height so the start is strictly inside (ours)
    region_margin: float = 1e-3
    # radius (m) of the disk a relaxed hold heads for when its region moved out of the straight way before it had one
    column_radius: float = 0.025
    # how much (m) a relaxed hold at level all shrinks the relaxed target on each side (ours): see Relaxation.inset
    landing_inset: float = 0.005
    # the lift cone of a relaxed post-grasp hold or post-place move (ours): radius (m) at the start, and how much (m)
    # it widens per metre risen, so the base joint may start turning towards the next step while the arm rises
    lift_radius: float = 0.005
    lift_slope: float = 1.0
    # weight of the height (and the rotation) against the horizontal distance in a crossing step's pose objective
    # (ours): rising comes first, the turn towards the next step takes what the joint limits leave
    lift_weight: float = 4.0
    # how far (m) above the exact post-grasp pose a relaxed hold carries an object into an empty region (ours; at most
    # inter's height): of 0.03-0.10, 0.05 took the least time (python -m core.bench execution)
    carry_rise: float = 0.05
    # how far (m) above the object cylinders' cut plane a relaxed post-place move ends (ours; 0.01 let the exact
    # pre-move that follows overshoot the line-cone by 1.7 mrad on its way up)
    clear_margin: float = 0.02
    # the relaxed hold heads straight for the destination only if that way keeps this far (m) outside W(l_z)
    # (ours; 0.05 let a campaign's hold from cool to heat, passing 0.2 m from the axis, stall against it)
    ahead_clearance: float = 0.08
    # extra room (m) at the start height of the cone trunk ahead: the arm still rises from the step before (ours)
    ahead_margin: float = 0.02
    # per region shape, the lean (horizontal per vertical) of the relaxed hold after a hold heading into an empty region
    # (ours): 1.0 for both (of 0-2 tried; python -m core.bench execution). Square regions had 0 while the relaxed hold's
    # pyramid planes kept Table 6.2's gain square_eta = 1, which throttled a leaning descent to about 1/s; at level all
    # they take relaxed_region_eta (Relaxation.relaxed_gain). A square lean of 1.75 stalled a thesis task on a guard
    ahead_lean: tuple[tuple[str, float], ...] = (("circle", 1.0), ("square", 1.0))
    # gain of the regions of the relaxed steps at level all (lift cone, cone trunk ahead, the relaxed hold's pyramid) (ours)
    relaxed_region_eta: float = 50.0
    # held-object guard W(c_j^held) (ours, issue 9): cylinders of radius r_held + r_j + guard_margin around
    # every resting object, evaluated at the held object's centre, under a conical roof of this slope
    guard_margin: float = 0.01
    guard_slope: float = 0.5
    guard_eta: float = 5.0
    # radius (m) of the free disk a relaxed hold into an occupied region lands in (ours, core.scene.packing)
    landing_radius: float = 0.01


@dataclass(frozen=True)
class ControllerParams:
    """Table 6.3: gain, damping, stop criteria and sampling time, per control objective."""

    period: float = 0.005  # sampling time T (5 ms)
    gain: float | None = None  # eta; None = the robot's (the Jaco's Table 6.3 value 100)
    damping: float = 0.001  # lambda
    error_norm: float = 0.009  # desired task error norm (converged at or below)
    pose_stability: float = 1e-6  # stability threshold, pose control
    plane_stability: float = 1e-4  # stability threshold, distance to plane control
    stability_count: int = 100  # maximal stability counter
    max_steps: int = 12_000  # time limit per action: 60 s of 5 ms steps (ours)
    solver: str = "osqp"  # "osqp" (default, the thesis's design) or "daqp"
    smoothing: float = 0.0  # mu of mu ||qdot - qdot_prev||^2 added to eq. (4.1) (ours)
    max_acceleration: float | None = None  # rad/s^2 bound on |qdot - qdot_prev| / T, 0 = none, None = the robot's (ours; 10)
    relax: str = "all"  # "place": the thesis's one relaxed step; "all": Table 4.1's relaxed column (ours, §7.2)

    def stability(self, objective_kind: str) -> float:
        return self.pose_stability if objective_kind == "pose" else self.plane_stability
