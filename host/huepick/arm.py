"""The arm as the firmware describes it: servo pulses -> joint angles -> world points.

Everything here is computed from the settings the firmware reports with
{"cmd":"get"} (README.md, "Serial protocol"), so the host never keeps its own copy of the
geometry or the servo calibration.

    settings = link.request({"cmd": "get"})
    angles = pulses_to_angles(pulses_by_channel, settings)
    points = chain_points(settings, angles)      # base, shoulder, elbow, wrist, tip
"""
import math

SERVOS = ("base", "shoulder", "elbow", "wrist", "roll", "grip")
ARM_JOINTS = ("base", "shoulder", "elbow", "wrist")
CHAIN_POINTS = ("base", "shoulder", "elbow", "wrist", "tip")


def servo_channel(settings, servo):
    return int(settings[f"{servo}_ch"])


def pulse_to_angle(pulse_us, settings, servo):
    """Joint angle (deg) of one servo's pulse, by its calibration: (pulse - zero) / us_deg."""
    return (pulse_us - settings[f"{servo}_zero"]) / settings[f"{servo}_us_deg"]


def pulses_to_angles(pulses_by_channel, settings, servos=ARM_JOINTS):
    """{servo: angle} from {channel: pulse_us}; servos whose channel has no pulse are left out."""
    angles = {}
    for servo in servos:
        channel = servo_channel(settings, servo)
        if channel in pulses_by_channel:
            angles[servo] = pulse_to_angle(pulses_by_channel[channel], settings, servo)
    return angles


def chain_points(settings, angles):
    """World (x, y, z) of the base foot, shoulder, elbow, wrist and gripper tip, in mm.

    Angles follow the firmware's conventions: the base turns counter-clockwise from
    arm_yaw; shoulder, elbow and wrist are measured from vertical and grow toward the
    reach direction (paper eq. 26-27).
    """
    heading = math.radians(settings["arm_yaw"] + angles["base"])
    cos_h, sin_h = math.cos(heading), math.sin(heading)
    x0, y0 = settings["arm_x"], settings["arm_y"]
    reach, height, direction = 0.0, settings["base_h"], 0.0
    points = [(x0, y0, 0.0), (x0, y0, height)]
    for link, joint in (("L1", "shoulder"), ("L2", "elbow"), ("L3", "wrist")):
        direction += math.radians(angles[joint])
        reach += settings[link] * math.sin(direction)
        height += settings[link] * math.cos(direction)
        points.append((x0 + reach * cos_h, y0 + reach * sin_h, height))
    return dict(zip(CHAIN_POINTS, points))


def tip_position(settings, angles):
    return chain_points(settings, angles)["tip"]


def tip_pitch(angles):
    """The gripper's angle below horizontal (deg): 90 points straight down."""
    return angles["shoulder"] + angles["elbow"] + angles["wrist"] - 90.0
