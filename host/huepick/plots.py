"""Pictures of what the arm did: top and side views of a pose, joint angles over time.

matplotlib is a dependency of the demo only (pip install -e 'host[demo]'); it is
imported here, not by the core host package.
"""
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from . import arm  # noqa: E402

LINK_COLOURS = ("#444444", "#1f77b4", "#2ca02c", "#d62728")
STEP_COLOUR = "#999999"


def _draw_chain(axis, coordinates, label):
    xs, ys = zip(*coordinates)
    axis.plot(xs, ys, "-", color="#555555", linewidth=4, solid_capstyle="round", zorder=2)
    axis.plot(xs[1:-1], ys[1:-1], "o", color="#222222", markersize=7, zorder=3, label=label)
    axis.plot(xs[-1], ys[-1], "v", color="#d62728", markersize=10, zorder=4, label="gripper tip")


def pose_views(settings, angles, path, *, plate_radius, object_xy=None, plate_xy=None, title=""):
    """Top view (world x-y) and side view (reach-height in the arm's plane) of one pose."""
    points = arm.chain_points(settings, angles)
    figure, (top, side) = plt.subplots(1, 2, figsize=(12, 5.5))

    base_x, base_y = settings["arm_x"], settings["arm_y"]
    reach_max = settings["L1"] + settings["L2"] + settings["L3"]
    top.add_patch(plt.Circle((base_x, base_y), reach_max, color="#1f77b4", alpha=0.06,
                             label="reach of the stretched arm"))
    _draw_chain(top, [(p[0], p[1]) for p in (points[name] for name in arm.CHAIN_POINTS)][1:],
                "joints")
    top.plot(base_x, base_y, "s", color="black", markersize=10, label="base axis")
    if object_xy is not None:
        top.plot(*object_xy, "o", color="#1f77b4", markersize=14, alpha=0.5,
                 label="object (true position)")
    if plate_xy is not None:
        top.add_patch(plt.Circle(plate_xy, plate_radius, fill=False, color="#8c564b", linewidth=2,
                                 label="plate"))
    yaw = math.radians(settings["arm_yaw"])
    top.annotate("", xy=(base_x + 60 * math.cos(yaw), base_y + 60 * math.sin(yaw)),
                 xytext=(base_x, base_y), arrowprops={"arrowstyle": "->", "color": "black"})
    top.text(base_x + 64 * math.cos(yaw), base_y + 64 * math.sin(yaw), "arm_yaw", fontsize=8)
    top.set_xlabel("world x (mm)")
    top.set_ylabel("world y (mm)")
    top.set_title("top view (z up, out of the page)")
    top.set_aspect("equal")
    top.grid(alpha=0.3)
    top.legend(loc="upper left", fontsize=8)

    heading = math.radians(settings["arm_yaw"] + angles["base"])

    def reach_of(point):
        return (point[0] - base_x) * math.cos(heading) + (point[1] - base_y) * math.sin(heading)

    side.axhline(0, color="#8c564b", linewidth=3, label="table (z = 0)")
    _draw_chain(side, [(reach_of(points[name]), points[name][2]) for name in arm.CHAIN_POINTS],
                "joints")
    if object_xy is not None:
        side.plot(reach_of((*object_xy, 0)), 0, "o", color="#1f77b4", markersize=14, alpha=0.5,
                  label="object")
    side.set_xlabel("reach from the base axis (mm)")
    side.set_ylabel("height above the table (mm)")
    side.set_title(f"side view in the arm's plane (base {angles['base']:.1f}°)")
    side.set_aspect("equal")
    side.set_xlim(-60, reach_max + 20)
    side.set_ylim(-20, settings["base_h"] + reach_max * 0.8)
    side.grid(alpha=0.3)
    side.legend(loc="upper right", fontsize=8)

    text = ", ".join(f"{name} {angles[name]:.1f}°" for name in arm.ARM_JOINTS)
    figure.suptitle(f"{title}\n{text}; pitch {arm.tip_pitch(angles):.1f}°")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def joint_angles_over_time(times_s, angles_by_servo, path, *, steps=(), title=""):
    """One line per servo angle over simulated time, with the pick's steps marked."""
    figure, axis = plt.subplots(figsize=(12, 5))
    for servo, colour in zip(arm.SERVOS, LINK_COLOURS + ("#9467bd", "#ff7f0e")):
        if servo in angles_by_servo:
            axis.step(times_s, angles_by_servo[servo], where="post", color=colour,
                      linewidth=1.6, label=servo)
    for time_s, name in steps:
        axis.axvline(time_s, color=STEP_COLOUR, linewidth=0.8, linestyle="--")
        axis.text(time_s, axis.get_ylim()[1], f" {name}", rotation=90, va="top", fontsize=8,
                  color="#555555")
    axis.set_xlabel("simulated time (s)")
    axis.set_ylabel("joint angle (deg)")
    axis.set_title(title or "joint angles during the pick (eased, synchronized moves)")
    axis.grid(alpha=0.3)
    axis.legend(loc="lower right", fontsize=8, ncol=3)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
